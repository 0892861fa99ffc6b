#include "app/bend_command.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include <unistd.h>

#include <fmt/format.h>

#include "app/bend_config.hpp"
#include "app/checkpoint_policy.hpp"
#include "app/generated_specimen.hpp"
#include "app/huge_pages.hpp"
#include "app/interrupt.hpp"
#include "app/mpi_launch.hpp"
#include "app/output_dir.hpp"
#include "app/plots.hpp"
#include "app/progress_line.hpp"
#include "app/resume_command.hpp"
#include "core/errors.hpp"
#include "core/parallel.hpp"
#include "core/version.hpp"
#include "quasi_static/petsc_env.hpp"
#include "quasi_static/static_run.hpp"

namespace flexdem::app {

cfg::Config load_bend_config(const BendOptions& opt) {
  if (!opt.config_text.empty())
    return cfg::Config::from_string(opt.config_text, opt.config_name, bend_schema(),
                                    opt.overrides);
  return cfg::Config::from_file(opt.config_path, bend_schema(), opt.overrides);
}

BendResult run_bend(const cfg::Config& c, const std::string& dir, bool force,
                    const std::string& command_line, const io::CheckpointReader* resume,
                    bool resume_specimen, std::shared_ptr<quasi_static::ElasticPath> elastic_path) {
  const auto wall0 = std::chrono::steady_clock::now();
  const std::string& src = c.source_name();
  if (c.integer("threads") > 0) parallel::set_threads(static_cast<int>(c.integer("threads")));
  std::error_code ec;
  // The resolved config; a run that resumes its generation keeps the command that started it.
  const std::string started_by =
      resume_specimen ? resolved_command(dir + "/config.resolved.toml", command_line) : command_line;
  auto resolved = [&](double dt) {
    std::vector<std::string> head = {fmt::format("flexdem {} (commit {})", version(), git_commit()),
                                     "command: " + started_by};
    if (dt > 0) head.push_back(fmt::format("dt_s resolved: {:.17g}", dt));
    return c.resolved_toml(head);
  };
  // Every key checked before any work (app/bend_config.hpp); the run (tests_virtual/bend_run.hpp).
  bending::RunSpec spec = read_bend(c);
  spec.static_solve.solve.elastic_path = std::move(elastic_path);
  const bool generate = spec.specimen.source == virtual_test::SpecimenSpec::Source::generate;
  bending::BendRun run(spec, dir, wall0);
  if (resume) {
    run.resume(*resume);
  } else {
    std::string generated;
    if (generate) {
      if (!resume_specimen) {
        prepare_output_dir(dir, force);
        std::filesystem::remove(dir + "/checkpoint.bin", ec);  // an earlier run's
        // Written again once dt is known; until then it tells `flexdem resume DIR` that an
        // interrupted generation in DIR/specimen belongs to this bending run.
        write_text_atomic(dir + "/config.resolved.toml", resolved(0));
      }
      try {
        generated = generate_specimen_for(c, dir + "/specimen", command_line, resume_specimen);
      } catch (const Interrupted& e) {
        throw Interrupted(e.signal, dir, e.step);  // resume the bending run, not its part
      }
    }
    run.load(generated);
  }
  if (const auto est = run.start())
    fmt::print("time step: auto, dt = {:.4g} s = {} x {:.4g} s critical (limited by {}; bonds: "
               "translation {:.3g} s, rotation {:.3g} s; contacts {:.3g} s; supports {:.3g} s)\n",
               est->dt_s, est->safety, est->critical_s, est->limiting, est->bond_translational_s,
               est->bond_rotational_s, est->contact_s, est->body_s);
  const Model& m = run.model();
  const State& s = run.state();
  const bending::Progress& progress = run.progress();
  if (!resume) {
    if (!generate) {
      prepare_output_dir(dir, force);
      std::filesystem::remove(dir + "/checkpoint.bin", ec);  // an earlier run's
    }
    write_text_atomic(dir + "/config.resolved.toml", resolved(m.dt_s));
  }
  fmt::print("{}", run.describe());
  const std::int64_t steps = run.steps();
  if (resume)
    fmt::print("resuming at step {} ({}, {} of {} loading steps done) from {}\n", s.step,
               progress.phase == bending::Progress::approach ? "approach" : "loading",
               progress.load_steps, steps, resume->name());
  run.open_outputs(resume);

  const auto t_load = std::chrono::steady_clock::now();
  const std::int64_t load_steps_at_start = progress.load_steps;
  ProgressLine line;
  // Checkpoints: every N steps and/or every so much wall time; the run can also be told to stop
  // (with a checkpoint) at a step or after a wall time, and stops so on SIGINT / SIGTERM.
  CheckpointPolicy policy(c, run.checkpoint_step(), wall0);
  const auto safe_point = [&](std::int64_t step) {
    using SP = bending::BendRun::SafePoint;
    const auto act = policy.at(step);
    return act == CheckpointPolicy::none ? SP::go_on
           : act == CheckpointPolicy::write ? SP::checkpoint
                                            : SP::checkpoint_and_stop;
  };
  double f_peak_N = 0;  // a static fracture's highest force so far (its progress line)
  const bool static_fracture = run.run_state().failure;
  const bending::SolverEnd end = run.run(safe_point, [&](const bending::Record& r) {
    if (r.point && static_fracture) {
      // A static run to fracture: equilibria and break events, no clock; the remaining time is
      // not known (the path after the peak is as long as the crack makes it).
      f_peak_N = std::max(f_peak_N, r.f_upper_N);
      if (!line.due()) return;
      const quasi_static::StaticPoint& pt = *r.point;
      line.print(fmt::format("increment {:>4d}  equilibria {:>6d}  events {:>5d}  broken {:>5d}  "
                             "dz = {:.4g} um  F = {:.4g} N ({:.0f} % of the peak){}",
                             pt.increment, pt.equilibria, pt.events, pt.broken, r.dz_m * 1e6,
                             r.f_upper_N,
                             f_peak_N > 0 ? 100 * r.f_upper_N / f_peak_N : 100.0,
                             pt.branch == quasi_static::StaticPoint::snap_back ? "  snap-back" : ""));
      return;
    }
    if (!line.due()) return;
    const double el =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_load).count();
    const double rate = static_cast<double>(progress.load_steps - load_steps_at_start) / el;
    line.print(fmt::format("step {:>9d}  t = {:.4g} s  dz = {:.4g} um  F = {:.4g} N  {:.3g} "
                           "steps/s  ETA {:.0f} s",
                           r.step, r.time_s, r.dz_m * 1e6, r.f_upper_N, rate,
                           static_cast<double>(steps - progress.load_steps) / rate));
  });
  if (end.kind == bending::SolverEnd::elsewhere) return BendResult{};  // rank 0 writes
  line.end();
  if (end.kind == bending::SolverEnd::stopped) {
    if (end.checkpointed) throw Interrupted(policy.stopped_by(), dir, run.checkpoint_step());
    throw Interrupted(
        interrupt_signal(), dir, end.increment,
        fmt::format("in increment {} of {} of the static solve; the static solver keeps no "
                    "checkpoint: the increments before it are in {}/force_displacement.csv, "
                    "and no result.json was written. Run the command again to solve it anew",
                    end.increment, end.total, dir));
  }
  const double wall = run.wall_s();
  const bending::Summary sum = run.summarize(wall, huge_pages_advised(), version(), git_commit());
  const LineFit& fit = sum.fit;
  const bool failure = run.run_state().failure;
  if (fit.n < 3 && !failure)
    throw InputError(fmt::format("{}: the fit window holds {} recorded points; record more "
                                 "often (run.record_every) or widen test.fit_window",
                                 src, fit.n));
  if (fit.n < 3)
    fmt::print(stderr, "flexdem bend: warning: only {} recorded points lie in test.fit_window "
                       "before the first break, too few for E (E_Pa is null); record more often "
                       "(run.record_every) or start the window earlier\n",
               fit.n);
  write_text_atomic(dir + "/result.json", sum.json);
  const BendResult& res = sum.result;
  const bending::FractureObserver& frac = run.run_state().fracture;
  fmt::print("E_voigt (affine upper bound) = {:.4g} GPa\n", res.E_voigt_Pa * 1e-9);
  if (failure)
    fmt::print("fracture: F_max = {:.4g} N at dz = {:.4g} um, flexural strength {:.4g} MPa; {} "
               "bonds broken{}; stopped at {}\n",
               frac.f_max, frac.dz_at_f_max * 1e6, sum.sigma_f_Pa * 1e-6,
               static_cast<std::int64_t>(frac.n_broken),
               frac.first_break_dz >= 0
                   ? fmt::format(", the first at dz = {:.4g} um", frac.first_break_dz * 1e6)
                   : std::string(),
               frac.stopped_by_drop > 0 ? "the force drop" : "test.dz_max");
  fmt::print("E = {:.4g} GPa (+- {:.2g}), slope {:.4g} N/m, r2 = {:.6f}, kinetic/elastic max "
             "{:.3g} ({}quasi-static), {} {} in {:.1f} s\n",
             res.E_Pa * 1e-9, res.E_std_err_Pa * 1e-9, fit.slope, fit.r2,
             res.kinetic_to_elastic_max, res.quasi_static ? "" : "NOT ", s.step, run.step_name(),
             wall);
  fmt::print("{}", run.report());
  const bool plotted = c.boolean("output.plots") && run_plot_script("plot_bending.py", {dir});
  fmt::print("outputs in {}/: result.json, force_displacement.csv, force_network.csv, {}"
             "particles.pvd, bonds.pvd, config.resolved.toml\n",
             dir, failure ? "breaks.csv, " : "");
  if (plotted)
    fmt::print("plots in {}/: force_displacement.png, stress_strain.png, force_network.png, "
               "positions_xz.png{}\n",
               dir, failure ? ", crack_path.png" : "");
  else
    fmt::print("plots: {}\n", plot_command("plot_bending.py", {dir}));
  return res;
}

int bend_command(const BendOptions& opt) {
  cfg::Config c = load_bend_config(opt);
  if (c.string("test.solver") != "static")
    refuse_mpi_launch(fmt::format("flexdem bend with test.solver = \"{}\"", c.string("test.solver")));
  install_interrupt_handlers();
  // `mpirun -n N flexdem bend ... test.solver = "static"`: every rank reads or makes the
  // specimen and runs the test up to its static solve, which then goes on each rank's slab
  // (tests_virtual/bending_static.hpp, quasi_static/slab.hpp); only rank 0 records, writes DIR
  // and prints. The other ranks write what comes before the solve into a private scratch
  // directory, removed when they are done, return after the solve, and print nothing but errors.
  if (c.string("test.solver") == "static" && quasi_static::mpi_size() > 1 &&
      quasi_static::mpi_rank() != 0) {
    std::error_code ec;
    const std::filesystem::path scratch =
        std::filesystem::temp_directory_path(ec) /
        fmt::format("flexdem-rank{}-{}", quasi_static::mpi_rank(), ::getpid());
    struct Remove {
      std::filesystem::path p;
      ~Remove() {
        std::error_code e;
        std::filesystem::remove_all(p, e);
      }
    } remove{scratch};
    BendOptions o = opt;
    o.overrides.push_back("output.plots=false");
    c = load_bend_config(o);
    if (!std::freopen("/dev/null", "w", stdout))
      throw std::runtime_error("cannot silence the standard output of MPI rank " +
                               std::to_string(quasi_static::mpi_rank()));
    run_bend(c, scratch.string(), true, opt.command_line);
    return 0;
  }
  run_bend(c, opt.out_dir, opt.force, opt.command_line);
  return 0;
}

BendResult read_bend_result(const std::string& path) { return bending::read_result(path); }

}  // namespace flexdem::app
