#include "static_bench.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <sys/resource.h>

#include "engine_bench.hpp"
#include "analysis/line_fit.hpp"
#include "quasi_static/petsc_env.hpp"
#include "tests_virtual/bending.hpp"
#include "tests_virtual/bending_static.hpp"

namespace flexdem::bench {

namespace {

// Peak resident memory of this process [MiB] (Linux: VmHWM of /proc/self/status).
double peak_rss_mib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) / 1024.0;
}

// Resets the peak so that the next size's figure is its own (Linux >= 4.0; elsewhere the peak
// stays the largest so far, which is the figure of the largest size run yet).
void reset_peak_rss() { std::ofstream("/proc/self/clear_refs") << "5"; }

struct Run {
  std::size_t n = 0, bonds = 0;
  double build_s = 0, seconds = 0, peak_mib = 0, E_Pa = 0, r2 = 0;
  bending::StaticStats stats;
};

// Least-squares slope of log(y) against log(x): the exponent of the growth.
double exponent(const std::vector<Run>& runs, double Run::*y) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double k = static_cast<double>(runs.size());
  for (const Run& r : runs) {
    const double lx = std::log(static_cast<double>(r.n)), ly = std::log(r.*y);
    sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
  }
  return (k * sxy - sx * sy) / (k * sxx - sx * sx);
}

}  // namespace

int run_static_bench(const StaticBenchOptions& opt) {
  quasi_static::petsc_init();
  const bool root = quasi_static::mpi_rank() == 0;
  const int ranks = quasi_static::mpi_size();
  auto say = [&](const std::string& text) {
    if (root) fmt::print("{}", text), std::fflush(stdout);
  };
  say(fmt::format("flexdem bench static: 3-point bending, quasi-static, linear solver {}, {} "
                  "increments over the fit window, on {} process(es)\n",
                  opt.linear_solver, opt.increments, ranks));
  std::vector<Run> runs;
  for (const std::size_t target : opt.sizes) {
    reset_peak_rss();
    Run run;
    const auto t0 = std::chrono::steady_clock::now();
    Model m;
    m.materials.push_back(Material{});
    m.finalize_pairs(0.9, 0.5);  // the bonds' contact parts need the pair table; again below
    // All three directions scaled together from the reference beam (about 9,500 spheres).
    const double scale = std::cbrt(static_cast<double>(target) / 9500.0);
    State s = make_bench_beam(m, opt.seed, target, scale);
    const Particles& p = s.particles;
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300, z0 = 1e300, z1 = -1e300;
    for (std::size_t a = 0; a < p.size(); ++a) {
      const double r = p.radius[a];
      x0 = std::min(x0, p.x[a]), x1 = std::max(x1, p.x[a]);
      y0 = std::min(y0, p.y[a] - r), y1 = std::max(y1, p.y[a] + r);
      z0 = std::min(z0, p.z[a] - r), z1 = std::max(z1, p.z[a] + r);
    }
    bending::Spec spec;
    spec.span_m = 0.843 * (x1 - x0);  // 3.6 mm of 4.27 mm in the reference
    spec.a_m = 0.5 * spec.span_m;
    spec.r_load_m = 100e-6 * scale;
    spec.dz_max_m = 5e-6 * scale;
    bending::add_supports(spec, m, s);
    m.finalize_pairs(0.9, 0.5);
    run.n = p.size();
    run.bonds = s.bonds.size();
    run.build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    bending::StaticSpec ss;
    ss.increments = opt.increments;
    ss.solve.linear_solver = opt.linear_solver;
    bending::Progress pr;
    std::vector<double> dz, f;
    const auto t1 = std::chrono::steady_clock::now();
    run.stats = bending::run_static(spec, ss, m, s, pr, [&](const bending::Record& r) {
      if (r.dz_m < ss.fit_window[0] * spec.dz_max_m * (1 - 1e-9)) return;
      dz.push_back(r.dz_m), f.push_back(r.f_upper_N);
    });
    run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    if (root) {  // (only rank 0 records, bending_static.hpp)
      const LineFit fit = fit_line(dz, f);
      run.E_Pa = bending::modulus_from_slope(spec, fit.slope, y1 - y0, z1 - z0);
      run.r2 = fit.r2;
    }
    run.peak_mib = quasi_static::mpi_max(peak_rss_mib());
    const bending::StaticStats& st = run.stats;
    say(fmt::format(
        "{:>8} particles, {:>8} bonds (beam {:.3g} x {:.3g} x {:.3g} mm, built in {:.1f} s): "
        "solve {:.2f} s (evaluation {:.2f}, assembly and factors {:.2f}, substitutions {:.2f}), "
        "{} Newton iterations ({} linear), {} factorisation(s), peak memory {:.0f} MiB per process; "
        "E = {:.4g} GPa, r2 = {:.6f}\n",
        run.n, run.bonds, (x1 - x0) * 1e3, (y1 - y0) * 1e3, (z1 - z0) * 1e3, run.build_s,
        run.seconds, st.evaluation_s, st.assembly_s, st.linear_s, st.newton_iterations,
        st.linear_iterations, st.factorizations, run.peak_mib, run.E_Pa * 1e-9, run.r2));
    runs.push_back(std::move(run));
  }
  std::ostringstream js;
  js << "{\"processes\": " << ranks << ", \"linear_solver\": \"" << opt.linear_solver
     << "\", \"runs\": [";
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const Run& r = runs[k];
    js << (k ? ", " : "")
       << fmt::format("{{\"n_particles\": {}, \"n_bonds\": {}, \"seconds\": {:.3f}, "
                      "\"peak_rss_mib\": {:.1f}, \"E_Pa\": {:.11g}, \"fit_r2\": {:.6f}, "
                      "\"newton_iterations\": {}, \"linear_iterations\": {}, \"factorizations\": {}, "
                      "\"linear_solver\": \"{}\"}}",
                      r.n, r.bonds, r.seconds, r.peak_mib, r.E_Pa, r.r2,
                      r.stats.newton_iterations, r.stats.linear_iterations, r.stats.factorizations,
                      r.stats.linear_solver);
  }
  js << "]";
  if (runs.size() >= 2)
    js << fmt::format(", \"time_exponent\": {:.3f}, \"memory_exponent\": {:.3f}",
                      exponent(runs, &Run::seconds), exponent(runs, &Run::peak_mib));
  js << "}";
  if (root && !opt.json_path.empty()) std::ofstream(opt.json_path) << js.str() << "\n";
  say(js.str() + "\n");
  return 0;
}

}  // namespace flexdem::bench
