#include "io/breaks_csv.hpp"

#include <stdexcept>

namespace flexdem::io {

namespace {
void write_row(std::FILE* f, const BondBreak& br) {
  std::fprintf(f, "%lld,%.17g,%lld,%lld,%.10g,%.10g,%.10g,%s,%.10g,%.10g,%.10g",
               static_cast<long long>(br.step), br.time_s, static_cast<long long>(br.id_i),
               static_cast<long long>(br.id_j), br.x, br.y, br.z,
               br.mode == laws::BondFailure::tension ? "tension" : "shear", br.sigma_max_Pa,
               br.tau_max_Pa, br.energy_J);
}
}  // namespace

void write_break_rows(std::FILE* f, const std::vector<BondBreak>& breaks) {
  for (const BondBreak& br : breaks) {
    write_row(f, br);
    std::fputc('\n', f);
  }
  if (std::fflush(f) != 0) throw std::runtime_error("cannot write breaks.csv");
}

void write_break_rows(std::FILE* f, const std::vector<BondBreak>& breaks, const BreakEvent& at) {
  for (const BondBreak& br : breaks) {
    write_row(f, br);
    std::fprintf(f, ",%lld,%.17g,%.10g\n", static_cast<long long>(at.event), at.dz_m, at.force_N);
  }
  if (std::fflush(f) != 0) throw std::runtime_error("cannot write breaks.csv");
}

}  // namespace flexdem::io
