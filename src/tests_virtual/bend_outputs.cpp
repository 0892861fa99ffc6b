#include "tests_virtual/bend_outputs.hpp"

#include <stdexcept>

#include <fmt/format.h>

#include "analysis/force_network.hpp"
#include "analysis/particle_loads.hpp"
#include "io/breaks_csv.hpp"

namespace flexdem::bending {

namespace {

io::CsvSeries open_series(const std::string& path, const std::vector<std::string>& columns,
                          const RunState& run, bool resume) {
  if (resume) return io::CsvSeries(path, columns.size(), run.csv_bytes);
  return io::CsvSeries(path, columns);
}

}  // namespace

BendOutputs::BendOutputs(const std::string& dir, const std::vector<std::string>& columns,
                         bool failure, RunState& run, const io::CheckpointReader* resume,
                         bool static_breaks)
    : dir_(dir),
      net_path_(dir + "/force_network.csv"),
      breaks_path_(dir + "/breaks.csv"),
      run_(run),
      csv_(open_series(dir + "/force_displacement.csv", columns, run, resume != nullptr)) {
  for (std::size_t k = 0; k < run.pvd_tags.size(); ++k) {
    pvd_p_.push_back({run.pvd_times[k], "particles_" + run.pvd_tags[k] + ".vtp"});
    pvd_b_.push_back({run.pvd_times[k], "bonds_" + run.pvd_tags[k] + ".vtp"});
  }
  if (resume) io::truncate_file(net_path_, run.net_bytes);
  net_ = std::fopen(net_path_.c_str(), resume ? "a" : "w");
  if (!net_) throw std::runtime_error("cannot write " + net_path_);
  if (!resume) std::fprintf(net_, "dz_m,cell,x_centre_m,lower_N,middle_N,upper_N\n");
  if (failure) {
    if (resume) io::truncate_file(breaks_path_, resume->scalar_i64("bend.breaks_bytes"));
    brk_ = std::fopen(breaks_path_.c_str(), resume ? "a" : "w");
    if (!brk_) throw std::runtime_error("cannot write " + breaks_path_);
    if (!resume) std::fputs(static_breaks ? io::kStaticBreaksCsvHeader : io::kBreaksCsvHeader, brk_);
  }
}

BendOutputs::~BendOutputs() {
  if (net_) std::fclose(net_);
  if (brk_) std::fclose(brk_);
}

void BendOutputs::breaks(const std::vector<BondBreak>& b) {
  if (brk_ && !b.empty()) io::write_break_rows(brk_, b);
}

void BendOutputs::breaks(const std::vector<BondBreak>& b, const io::BreakEvent& at) {
  if (brk_ && !b.empty()) io::write_break_rows(brk_, b, at);
}

void BendOutputs::snapshot(const Model& m, const State& s, double dz) {
  const ForceNetwork fnw = force_network(m, s, run_.box_m);
  for (int ix = 0; ix < fnw.nx; ++ix)
    std::fprintf(net_, "%.10g,%d,%.10g,%.10g,%.10g,%.10g\n", dz, ix, fnw.x_centre(ix),
                 fnw.at(0, ix), fnw.at(1, ix), fnw.at(2, ix));
  std::fflush(net_);
  // Displacements in the xz plane since the start, the beam's bending deflection.
  const std::size_t n = s.particles.size();
  std::vector<double> disp(3 * n);
  for (std::size_t k = 0; k < n; ++k) {
    disp[3 * k] = s.particles.x[k] - run_.ux0[k];
    disp[3 * k + 1] = 0.0;
    disp[3 * k + 2] = s.particles.z[k] - run_.uz0[k];
  }
  const std::string tag = fmt::format("{:07.0f}nm", dz * 1e9);
  io::write_particles_vtp(dir_ + "/particles_" + tag + ".vtp", s.particles,
                          {{"compressive_force_N", 1, compressive_force(m, s)},
                           {"displacement_xz_m", 3, disp}});
  io::write_bonds_vtp(dir_ + "/bonds_" + tag + ".vtp", s.particles, s.bonds);
  run_.pvd_times.push_back(s.time_s), run_.pvd_tags.push_back(tag);
  pvd_p_.push_back({s.time_s, "particles_" + tag + ".vtp"});
  pvd_b_.push_back({s.time_s, "bonds_" + tag + ".vtp"});
  io::write_pvd(dir_ + "/particles.pvd", pvd_p_);
  io::write_pvd(dir_ + "/bonds.pvd", pvd_b_);
}

void BendOutputs::sync() {
  run_.csv_bytes = csv_.sync();
  if (std::fflush(net_) != 0) throw std::runtime_error("cannot write " + net_path_);
  run_.net_bytes = static_cast<std::int64_t>(std::ftell(net_));
  if (brk_) {
    if (std::fflush(brk_) != 0) throw std::runtime_error("cannot write " + breaks_path_);
    run_.breaks_bytes = static_cast<std::int64_t>(std::ftell(brk_));
  }
}

void BendOutputs::close() {
  csv_.close();
  if (net_) std::fclose(net_), net_ = nullptr;
  if (brk_) std::fclose(brk_), brk_ = nullptr;
}

}  // namespace flexdem::bending
