#include "app/compress_command.hpp"

#include <chrono>

#include <fmt/format.h>

#include "app/compress_config.hpp"
#include "app/output_dir.hpp"
#include "app/plots.hpp"
#include "app/progress_line.hpp"
#include "core/errors.hpp"
#include "core/parallel.hpp"
#include "core/version.hpp"

namespace flexdem::app {

CompressResult run_compress(const cfg::Config& c, const std::string& dir, bool force,
                            const std::string& command_line) {
  const auto wall0 = std::chrono::steady_clock::now();
  const std::string& src = c.source_name();
  if (c.integer("threads") > 0) parallel::set_threads(static_cast<int>(c.integer("threads")));
  const compression::RunSpec spec = read_compress(c);
  // The beam, its grips and gauges, the model and the engine (tests_virtual/compress_run.hpp).
  compression::CompressRun run(spec);
  const Model& m = run.model();
  const State& s = run.state();
  const compression::Layout& lay = run.layout();
  if (const auto& est = run.time_step_estimate())
    fmt::print("time step: auto, dt = {:.4g} s = {} x {:.4g} s critical (limited by {})\n",
               m.dt_s, est->safety, est->critical_s, est->limiting);
  prepare_output_dir(dir, force);
  write_text_atomic(dir + "/config.resolved.toml",
                    c.resolved_toml({fmt::format("flexdem {} (commit {})", version(), git_commit()),
                                     "command: " + command_line,
                                     fmt::format("dt_s resolved: {:.17g}", m.dt_s)}));
  fmt::print("flexdem compress: {} particles, {} bonds; uniaxial {} along x to strain {:.3g}, "
             "grips {} + {} particles {:.4g} mm apart, gauge {:.4g} mm; {} on {} thread(s)\n",
             s.particles.size(), s.bonds.size(), spec.test.tension ? "tension" : "compression",
             spec.test.strain_max, lay.left.size(), lay.right.size(), lay.grip_length_m * 1e3,
             (lay.gauge_x0_right - lay.gauge_x0_left) * 1e3,
             spec.is_static ? fmt::format("static, {} increments", run.steps())
                            : fmt::format("v = {:.3g} mm/s, dt = {:.4g} s ({} steps)",
                                          spec.test.v_load_m_s * 1e3, m.dt_s, run.steps()),
             parallel::threads());

  ProgressLine progress;
  run.run(dir, [&](const compression::Record& r) {
    if (progress.due())
      progress.print(fmt::format("step {:>9d}  strain {:.4g}  stress {:.4g} MPa", r.step,
                                 r.strain_gauge, r.stress_Pa * 1e-6));
  });
  progress.end();
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const compression::Summary sum = run.summarize(wall, version(), git_commit());
  const LineFit& fit = sum.fit;
  if (fit.n < 3)
    throw InputError(fmt::format("{}: the fit window holds {} recorded points; record more "
                                 "often (run.record_every) or widen test.fit_window",
                                 src, fit.n));
  write_text_atomic(dir + "/result.json", sum.json);
  const CompressResult& res = sum.result;
  fmt::print("E = {:.4g} GPa (+- {:.2g}), r2 = {:.6f}, E_voigt (affine upper bound) = {:.4g} GPa, "
             "kinetic/elastic max {:.3g} ({}quasi-static), {} {} in {:.1f} s\n",
             res.E_Pa * 1e-9, res.E_std_err_Pa * 1e-9, fit.r2, res.E_voigt_Pa * 1e-9,
             res.kinetic_to_elastic_max, res.quasi_static ? "" : "NOT ", s.step,
             spec.is_static ? "increments" : "steps", wall);
  if (spec.is_static) {
    const quasi_static::StaticStats& st = run.static_stats();
    fmt::print("static solve: {} increments, {} Newton iterations, largest residual {:.2g} of the "
               "grips' force; {:.2f} s ({}, {} linear iterations, {} factorisation(s))\n",
               st.increments - 1, st.newton_iterations, st.residual_rel, st.solve_wall_time_s,
               st.linear_solver, st.linear_iterations, st.factorizations);
  }
  const bool plotted = c.boolean("output.plots") && run_plot_script("plot_compression.py", {dir});
  fmt::print("outputs in {}/: result.json, stress_strain.csv, config.resolved.toml{}\n", dir,
             plotted ? ", stress_strain.png" : "");
  if (!plotted) fmt::print("plots: {}\n", plot_command("plot_compression.py", {dir}));
  return res;
}

int compress_command(const CompressOptions& opt) {
  const cfg::Config c = cfg::Config::from_file(opt.config_path, compress_schema(), opt.overrides);
  run_compress(c, opt.out_dir, opt.force, opt.command_line);
  return 0;
}

}  // namespace flexdem::app
