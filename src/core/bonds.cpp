#include "core/bonds.hpp"

#include <limits>

namespace flexdem {

void Bonds::add(std::int64_t pid_i, std::int64_t pid_j, std::uint32_t si, std::uint32_t sj,
                double kn_, double kt_, double rb_, double hertz_k_, double n_x, double n_y,
                double n_z) {
  using L = Law;
  Row row{};  // zero loads
  row[L::col_kn] = kn_, row[L::col_kt] = kt_, row[L::col_rb] = rb_, row[L::col_hertz_k] = hertz_k_;
  // No failure unless strengths are assigned (scene/bond_strength.hpp).
  row[L::col_sigma_c] = row[L::col_tau_c] = std::numeric_limits<double>::infinity();
  row[L::col_nx] = n_x, row[L::col_ny] = n_y, row[L::col_nz] = n_z;
  add_row(pid_i, pid_j, si, sj, row);
}

}  // namespace flexdem
