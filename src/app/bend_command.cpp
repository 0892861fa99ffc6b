#include "app/bend_command.hpp"
#include "app/huge_pages.hpp"

#include "core/parallel.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <numbers>
#include <optional>

#include <unistd.h>

#include <fmt/format.h>

#include "analysis/energy.hpp"
#include "analysis/energy_guard.hpp"
#include "analysis/force_network.hpp"
#include "analysis/particle_loads.hpp"
#include "analysis/voigt.hpp"
#include "app/generate_command.hpp"
#include "app/checkpoint_policy.hpp"
#include "app/interrupt.hpp"
#include "app/mpi_launch.hpp"
#include "app/resume_command.hpp"
#include "app/output_dir.hpp"
#include "app/plots.hpp"
#include "app/specimen_config.hpp"
#include "app/strength_config.hpp"
#include "app/sweep_command.hpp"
#include "core/errors.hpp"
#include "core/version.hpp"
#include "integrate/time_step.hpp"
#include "io/checkpoint.hpp"
#include "io/breaks_csv.hpp"
#include "io/checkpoint_state.hpp"
#include "io/csv_series.hpp"
#include "io/state_file.hpp"
#include "io/vtk.hpp"
#include "scene/bonding.hpp"
#include "step/engine.hpp"
#include "quasi_static/linear_solver.hpp"
#include "tests_virtual/bend_run.hpp"
#include "tests_virtual/bending.hpp"
#include "tests_virtual/bending_static.hpp"

namespace flexdem::app {

using cfg::Dim;

cfg::Schema bend_schema() {
  cfg::Schema s;
  s.integer("threads").def(0).ge(0).doc("Threads; 0 uses FLEXDEM_THREADS, else OMP_NUM_THREADS, else every CPU this process may use.");
  add_specimen_keys(s, {121, 8, 8});

  s.table("test", "The bending test (spec §5).");
  s.real("test.span", Dim::length).def(3.6e-3).gt(0).doc("Span L of the lower supports.");
  s.real_or_auto("test.a", Dim::length).def("auto")
      .doc("Distance a from a lower to the neighbouring upper support; \"auto\" = L/2 (3-point).");
  s.real("test.r_load", Dim::length).def(100e-6).gt(0).doc("Support radius.");
  s.real("test.v_load", Dim::velocity).def(10e-3).gt(0).doc("Loading speed of the upper support(s).");
  s.real("test.dz_max", Dim::length).def(5e-6).gt(0).doc("Final displacement.");
  s.real("test.approach_gap", Dim::length).def(10e-9).gt(0)
      .doc("Starting gap between each support and the beam; supports close it at test.v_load.");
  s.real_list("test.fit_window", Dim::none).def(std::vector<double>{0.3, 1.0})
      .doc("Fit window [start, end] as fractions of test.dz_max (default 30 % to 100 %).");
  s.real("test.ramp", Dim::none).def(0.0).ge(0).lt(1)
      .doc("Fraction of test.dz_max over which the loading speed rises smoothly (half cosine) "
           "from 0 to test.v_load; 0 (the study's procedure) starts at full speed. A ramp of 0.1 "
           "to 0.35 reduces the ringing of the beam (docs/bending.md).");
  s.boolean("test.remove_drift").def(true)
      .doc("Remove the rigid drift every step: the mean x and y velocity of the particles and "
           "the rigid rotation rate about z (frictionless supports hold none of them; "
           "docs/bending.md).");
  s.real_list("test.snapshots", Dim::none).def(std::vector<double>{0.5, 1.0})
      .doc("Displacements, as fractions of test.dz_max, at which the force network and VTK "
           "snapshots are written (the first recorded point at or beyond each).");
  s.real("test.stop_drop", Dim::none).def(0.3).ge(0).lt(1)
      .doc("With bond failure on ([strength]): the test ends once bonds have broken and the "
           "force has stayed below this fraction of its peak over a further test.stop_hold times "
           "the displacement at the peak, or at test.dz_max; 0 always runs to test.dz_max.");
  s.real("test.stop_hold", Dim::none).def(0.1).ge(0)
      .doc("See test.stop_drop: how long (as a fraction of the displacement at the peak force) "
           "the force must stay low, so that a momentary dip (the beam springing off a support "
           "as a break releases a stress wave) does not end the test.");
  s.string("test.solver").def("explicit").choices({"explicit", "static"})
      .doc("\"explicit\": time integration at test.v_load (spec §5); \"static\": the "
           "quasi-static limit, the equilibrium of the bonded network at each load increment by "
           "Newton's method on PETSc (spec §9, docs/static-solver.md).");
  s.integer("test.increments").def(10).ge(1)
      .doc("test.solver = \"static\": load increments over test.fit_window; the increments "
           "from 0 to the window's start are as long.");
  s.real("test.tolerance", Dim::none).def(1e-8).gt(0)
      .doc("test.solver = \"static\": Newton converges when every particle's net force (and "
           "moment over the mean radius) is below this fraction of the support force.");
  s.integer("test.max_iterations").def(60).ge(1)
      .doc("test.solver = \"static\": Newton iterations per increment before the run stops "
           "with an error.");
  s.string("test.linear_solver").def("auto").choices({"auto", "cholesky", "cg-gamg", "cg-hypre"})
      .doc("test.solver = \"static\": \"cholesky\" (a MUMPS factor kept across the Newton "
           "iterations, updated for the support contacts), \"cg-gamg\" or \"cg-hypre\" "
           "(conjugate gradients with algebraic multigrid); \"auto\": cholesky up to 2,000 "
           "particles (docs/static-solver.md).");
  s.string("test.petsc_options").def("")
      .doc("test.solver = \"static\": extra PETSc options, e.g. \"-ksp_monitor\" or "
           "\"-pc_factor_mat_solver_type petsc\".");
  s.real("test.density_scale", Dim::none).def(1.0).gt(0)
      .doc("Multiplies every particle's mass and inertia (density scaling for quasi-static "
           "runs); the result records it.");

  s.table("run", "Time stepping and recording.");
  s.real_or_auto("run.dt", Dim::time).def("auto").gt(0).doc("Time step, or \"auto\".");
  s.real("run.dt_safety", Dim::none).def(0.7).gt(0).le(1)
      .doc("Safety factor of dt = \"auto\" on the engine's critical-step bound, which is itself "
           "1.5 to 2 times below the step where a bent beam goes unstable (docs/bending.md).");
  s.integer("run.record_every").def(100).ge(1).doc("Loading steps between recorded points.");
  s.table("output", "What is written besides result.json and the CSV files.");
  s.boolean("output.plots").def(true)
      .doc("Write the PNG plots (scripts/plot_bending.py, needs /usr/bin/python3 with numpy and "
           "matplotlib) at the end of the run.");
  add_checkpoint_keys(s, "one time step of the approach or the loading");
  s.table("damping", "Optional global viscous damping.");
  s.real("damping.viscous_rate", Dim::rate).def(0.0).ge(0).doc("Mass-proportional damping rate.");
  return s;
}


cfg::Config load_bend_config(const BendOptions& opt) {
  if (!opt.config_text.empty())
    return cfg::Config::from_string(opt.config_text, opt.config_name, bend_schema(),
                                    opt.overrides);
  return cfg::Config::from_file(opt.config_path, bend_schema(), opt.overrides);
}

std::string generate_specimen_for(const cfg::Config& c, const std::string& dir,
                                  const std::string& command_line, bool resume) {
  const std::string state = dir + "/specimen.state", ck = dir + "/checkpoint.bin";
  int rc = 0;
  std::string from;
  if (resume && std::filesystem::exists(state)) return state;
  if (resume && std::filesystem::exists(ck)) {
    // Generation was interrupted: continue it from its checkpoint with its own resolved config.
    const io::CheckpointReader r = read_run_checkpoint(ck, "generate");
    const cfg::Config gc =
        cfg::Config::from_file(dir + "/config.resolved.toml", generate_schema(), {});
    from = gc.source_name();
    rc = run_generate(gc, dir, true, command_line + " (specimen generation, resumed)", &r);
  } else {
    GenerateOptions g;
    g.config_path = cfg::required_path(c, "specimen.generator", "specimen.source = \"generate\"");
    g.out_dir = dir;
    g.overrides = c.string_list("specimen.generator_set");
    if (c.present("seed")) g.overrides.push_back(fmt::format("seed={}", c.integer("seed")));
    // The bending run's checkpoint policy covers its generation too (a step there is a FIRE
    // iteration; checkpoint.stop_at_step counts bending steps only).
    g.overrides.push_back(fmt::format("checkpoint.every_wall={:.17g}", c.real("checkpoint.every_wall")));
    g.overrides.push_back(
        fmt::format("checkpoint.stop_after_wall={:.17g}", c.real("checkpoint.stop_after_wall")));
    g.force = true;
    g.command_line = command_line + " (specimen generation)";
    from = g.config_path;
    rc = generate_command(g);
  }
  if (rc != 0)
    throw InputError(fmt::format("{}: the specimen generated from '{}' into {} does not meet the "
                                 "generator's bounds (see its summary.json); no bending test was "
                                 "run on it",
                                 c.source_name(), from, dir));
  return state;
}

BendResult run_bend(const cfg::Config& c, const std::string& dir, bool force,
                    const std::string& command_line, const io::CheckpointReader* resume,
                    bool resume_specimen) {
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

  // ---- the test's own keys, checked before any work ----
  bending::Spec spec;
  spec.span_m = c.real("test.span");
  spec.a_m = c.is_auto("test.a") ? 0.5 * spec.span_m : c.real("test.a");
  spec.r_load_m = c.real("test.r_load");
  spec.v_load_m_s = spec.v_approach_m_s = c.real("test.v_load");
  spec.dz_max_m = c.real("test.dz_max");
  spec.approach_gap_m = c.real("test.approach_gap");
  spec.remove_drift = c.boolean("test.remove_drift");
  spec.ramp = c.real("test.ramp");
  const double L = spec.span_m, a = spec.a_m;
  if (!(a > 0) || a > 0.5 * L * (1 + 1e-12))
    throw InputError(fmt::format("{}: key 'test.a' = {:g} m must satisfy 0 < a <= L/2 = {:g} m",
                                 src, a, 0.5 * L));
  if (!spec.three_point() && a > 0.5 * L - spec.r_load_m)
    throw InputError(fmt::format("{}: key 'test.a' = {:g} m puts the two upper cylinders (radius "
                                 "{:g} m) into each other: 4-point bending needs a <= L/2 - r_load "
                                 "= {:g} m (or a = L/2 for 3-point)",
                                 src, a, spec.r_load_m, 0.5 * L - spec.r_load_m));
  const std::vector<double> win = c.real_list("test.fit_window");
  if (win.size() != 2 || !(win[0] >= 0 && win[0] < win[1] && win[1] <= 1))
    throw InputError(fmt::format("{}: key 'test.fit_window' must be [start, end] with 0 <= start "
                                 "< end <= 1 (fractions of test.dz_max): it lies outside the "
                                 "recorded curve otherwise",
                                 src));
  if (!spec.three_point() && a < 0.25 * L)
    fmt::print(stderr, "flexdem bend: warning: a/L = {:.3g} is below 0.25, outside the usual "
                       "range of the bending standards\n",
               a / L);
  std::vector<double> snaps = c.real_list("test.snapshots");
  for (double f : snaps)
    if (!(f >= 0 && f <= 1))
      throw InputError(fmt::format("{}: key 'test.snapshots' holds {:g}: entries are fractions "
                                   "of test.dz_max between 0 and 1",
                                   src, f));

  const StrengthSpec strength = read_strength(c);
  const bool is_static = c.string("test.solver") == "static";
  bending::StaticSpec ss;
  ss.increments = static_cast<int>(c.integer("test.increments"));
  ss.fit_window = {win[0], win[1]};
  ss.tolerance = c.real("test.tolerance");
  ss.max_iterations = static_cast<int>(c.integer("test.max_iterations"));
  ss.linear_solver = c.string("test.linear_solver");
  ss.petsc_options = c.string("test.petsc_options");
  // SIGINT / SIGTERM: the static solve stops before its next Newton iteration (it keeps no
  // checkpoint; the explicit run stops at its next step with one).
  ss.stop_requested = [] { return interrupt_signal() != 0; };
  if (is_static && strength.failure())
    throw InputError(fmt::format("{}: test.solver = \"static\" does not model bond failure yet: "
                                 "leave out [strength] (or set strength.distribution = \"none\"), "
                                 "or use test.solver = \"explicit\"",
                                 src));

  Model m;
  const virtual_test::SpecimenSpec specimen = read_specimen(c);
  virtual_test::configure_model(specimen, m);
  State s;
  const double kn = c.real("bond.kn"), kt = kn / c.real("bond.kn_kt_ratio");
  const double rb = c.real("bond.radius");
  const double ds = c.real("test.density_scale");
  // Everything of the run besides the engine State (tests_virtual/bend_run.hpp): the specimen's
  // reference data, the progress, the observers and the files' bookkeeping.
  bending::RunState run;
  if (resume) {
    // Everything that depends on the specimen as it was at the start comes from the checkpoint.
    const io::CheckpointReader& r = *resume;
    io::load_state(r, s);
    run.load(r, s.particles.size());
    m.dt_s = run.dt_s;
    bending::add_support_shapes(spec, m, run.support_length_m);
    if (m.bodies.size() != s.bodies.size())
      throw io::CheckpointError(r.name() + ": the checkpoint's supports do not match test.a");
  } else {
    std::string generated;
    if (c.string("specimen.source") == "generate") {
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
    run.box_m = virtual_test::load_specimen(specimen, m, s, generated).box_m;
    const auto [xmin, xmax] = virtual_test::x_extent(s);
    if (-0.5 * L < xmin || 0.5 * L > xmax)
      throw InputError(fmt::format("{}: key 'test.span' = {:g} m is longer than the beam (particle "
                                   "centres span x = {:g} .. {:g} m)",
                                   src, L, xmin, xmax));
    virtual_test::scale_density(s, ds);
    // Affine upper bound from the specimen's own bond list, before the supports touch it.
    run.E_voigt_Pa = voigt_bound(m, s, run.box_m[0] * run.box_m[1] * run.box_m[2]).E_x_Pa;
    run.support_length_m = bending::add_supports(spec, m, s);
    run.ux0.resize(s.particles.size()), run.uz0.resize(s.particles.size());
    for (std::size_t k = 0; k < s.particles.size(); ++k)
      run.ux0[k] = s.particles.x[k], run.uz0[k] = s.particles.z[k];
  }
  run.fit.window = {win[0], win[1]};
  const std::array<double, 3>& box = run.box_m;
  m.finalize_pairs(c.real("contact.restitution"), c.real("contact.friction"));
  m.viscous_damping_per_s = c.real("damping.viscous_rate");
  double rmin = 1e300;
  for (double r : s.particles.radius) rmin = std::min(rmin, r);
  m.neighbor_skin_m = 0.1 * rmin;
  std::optional<Engine> engine;
  if (is_static) {
    // No time steps: the records carry the time an explicit run at test.v_load would reach.
    m.dt_s = 0;
    run.dt_s = 0;
    update_energy(m, s);
    run.energy0_J = s.energy.total();
  } else if (resume) {
    engine.emplace(m, s, Engine::Resume{});
  } else {
    engine.emplace(m, s);
    if (c.is_auto("run.dt")) {
      const TimeStepEstimate est = estimate_time_step(m, s, c.real("run.dt_safety"), 0.01);
      m.dt_s = est.dt_s;
      fmt::print("time step: auto, dt = {:.4g} s = {} x {:.4g} s critical (limited by {}; bonds: "
                 "translation {:.3g} s, rotation {:.3g} s; contacts {:.3g} s; supports {:.3g} s)\n",
                 m.dt_s, est.safety, est.critical_s, est.limiting, est.bond_translational_s,
                 est.bond_rotational_s, est.contact_s, est.body_s);
    } else {
      m.dt_s = c.real("run.dt");
    }
    run.dt_s = m.dt_s;
    // Energy the beam holds before the test (kinetic plus elastic, e.g. bonds balancing the
    // Hertz force of overlapping bonded spheres, released when contact.bonded_hertz = false).
    update_energy(m, s);
    run.energy0_J = s.energy.total();
  }
  // Stops an unstable integration (analysis/energy_guard.hpp); the supports do the work.
  const EnergyGuard guard{run.energy0_J, m.dt_s, "supports",
                          ", or overlapping input. The last checkpoint, if any, is kept"};
  bending::Progress& progress = run.progress;
  bending::FractureObserver& frac = run.fracture;
  // A clock read per stage: the result says where the time goes.
  if (engine) engine->enable_timing(true);
  const std::int64_t steps =
      is_static ? bending::static_increments(ss) : bending::loading_steps(spec, m.dt_s);
  if (!resume) {
    if (c.string("specimen.source") != "generate") {
      prepare_output_dir(dir, force);
      std::filesystem::remove(dir + "/checkpoint.bin", ec);  // an earlier run's
    }
    write_text_atomic(dir + "/config.resolved.toml", resolved(m.dt_s));
  }
  if (is_static)
    fmt::print("flexdem bend: {} particles, {} bonds; {}-point bending, L = {:.4g} mm, a = {:.4g} "
               "mm, quasi-static to {:.3g} um in {} increments (Newton, linear solver {}) on {} "
               "process(es)\n",
               s.particles.size(), s.bonds.size(), spec.three_point() ? 3 : 4, L * 1e3, a * 1e3,
               spec.dz_max_m * 1e6, steps, ss.linear_solver, quasi_static::mpi_size());
  else
    fmt::print("flexdem bend: {} particles, {} bonds; {}-point bending, L = {:.4g} mm, a = {:.4g} "
               "mm, v = {:.3g} mm/s to {:.3g} um; dt = {:.4g} s ({} loading steps) on {} "
               "thread(s)\n",
               s.particles.size(), s.bonds.size(), spec.three_point() ? 3 : 4, L * 1e3, a * 1e3,
               spec.v_load_m_s * 1e3, spec.dz_max_m * 1e6, m.dt_s, steps, parallel::threads());
  if (resume)
    fmt::print("resuming at step {} ({}, {} of {} loading steps done) from {}\n", s.step,
               progress.phase == bending::Progress::approach ? "approach" : "loading",
               progress.load_steps, steps, resume->name());

  std::vector<std::string> cols = {"time_s", "dz_m"};
  for (const auto& b : m.bodies) cols.push_back(b.name + "_fz_N");
  for (const char* q : {"F_upper_N", "flexural_stress_Pa", "flexural_strain", "kinetic_J",
                        "elastic_J"})
    cols.push_back(q);
  // With failure: the bonds broken so far, and the energy they took with them.
  const bool failure = (engine && engine->workspace().bond_failure) || s.bonds.broken() > 0;
  // No bond breaks in a static solve, whose distributed form leaves `s` without its bonds
  // between snapshots (tests_virtual/bending_static.hpp): its count is the specimen's.
  const std::size_t broken_static = is_static ? s.bonds.broken() : 0;
  run.failure = failure;
  if (failure) cols.push_back("broken_bonds"), cols.push_back("fracture_J");
  std::optional<io::CsvSeries> csv_opt;
  if (resume) csv_opt.emplace(dir + "/force_displacement.csv", cols.size(), run.csv_bytes);
  else csv_opt.emplace(dir + "/force_displacement.csv", cols);
  io::CsvSeries& csv = *csv_opt;
  const double w = box[1], h = box[2];
  // Force network and VTK snapshots at the requested displacements (spec §5).
  std::sort(snaps.begin(), snaps.end());
  std::vector<io::PvdEntry> pvd_p, pvd_b;
  for (std::size_t k = 0; k < run.pvd_tags.size(); ++k) {
    pvd_p.push_back({run.pvd_times[k], "particles_" + run.pvd_tags[k] + ".vtp"});
    pvd_b.push_back({run.pvd_times[k], "bonds_" + run.pvd_tags[k] + ".vtp"});
  }
  const std::string net_path = dir + "/force_network.csv";
  if (resume) io::truncate_file(net_path, run.net_bytes);
  std::FILE* net = std::fopen(net_path.c_str(), resume ? "a" : "w");
  if (!net) throw std::runtime_error("cannot write " + net_path);
  if (!resume) std::fprintf(net, "dz_m,cell,x_centre_m,lower_N,middle_N,upper_N\n");
  // One line per broken bond (docs/failure.md), written as the bonds break.
  const std::string breaks_path = dir + "/breaks.csv";
  std::FILE* brk = nullptr;
  if (failure) {
    if (resume) io::truncate_file(breaks_path, resume->scalar_i64("bend.breaks_bytes"));
    brk = std::fopen(breaks_path.c_str(), resume ? "a" : "w");
    if (!brk) throw std::runtime_error("cannot write " + breaks_path);
    if (!resume)
      std::fputs(io::kBreaksCsvHeader, brk);
  }
  auto snapshot = [&](double dz) {
    const ForceNetwork fnw = force_network(m, s, box);
    for (int ix = 0; ix < fnw.nx; ++ix)
      std::fprintf(net, "%.10g,%d,%.10g,%.10g,%.10g,%.10g\n", dz, ix, fnw.x_centre(ix),
                   fnw.at(0, ix), fnw.at(1, ix), fnw.at(2, ix));
    std::fflush(net);
    const std::size_t n = s.particles.size();
    std::vector<double> disp(3 * n);
    for (std::size_t k = 0; k < n; ++k) {
      disp[3 * k] = s.particles.x[k] - run.ux0[k];
      disp[3 * k + 1] = 0.0;
      disp[3 * k + 2] = s.particles.z[k] - run.uz0[k];
    }
    const std::string tag = fmt::format("{:07.0f}nm", dz * 1e9);
    io::write_particles_vtp(dir + "/particles_" + tag + ".vtp", s.particles,
                            {{"compressive_force_N", 1, compressive_force(m, s)},
                             {"displacement_xz_m", 3, disp}});
    io::write_bonds_vtp(dir + "/bonds_" + tag + ".vtp", s.particles, s.bonds);
    run.pvd_times.push_back(s.time_s), run.pvd_tags.push_back(tag);
    pvd_p.push_back({s.time_s, "particles_" + tag + ".vtp"});
    pvd_b.push_back({s.time_s, "bonds_" + tag + ".vtp"});
    io::write_pvd(dir + "/particles.pvd", pvd_p);
    io::write_pvd(dir + "/bonds.pvd", pvd_b);
  };
  const std::int64_t every = c.integer("run.record_every");
  const auto t_load = std::chrono::steady_clock::now();
  auto last_print = t_load;
  const std::int64_t load_steps_at_start = progress.load_steps, step_at_start = s.step;
  const double wall_before = run.wall_s;
  const bool tty = isatty(fileno(stdout));
  // Checkpoints: every N steps and/or every so much wall time; the run can also be told to stop
  // (with a checkpoint) at a step or after a wall time, and stops so on SIGINT / SIGTERM.
  CheckpointPolicy policy(c, s.step, wall0);
  auto write_checkpoint = [&] {
    io::CheckpointWriter cw;
    cw.put_text("run.kind", "bend");
    cw.put_text("run.flexdem_version", version());
    io::save_state(cw, s);
    run.csv_bytes = csv.sync();
    if (std::fflush(net) != 0) throw std::runtime_error("cannot write " + net_path);
    run.net_bytes = static_cast<std::int64_t>(std::ftell(net));
    if (brk) {
      if (std::fflush(brk) != 0) throw std::runtime_error("cannot write " + breaks_path);
      run.breaks_bytes = static_cast<std::int64_t>(std::ftell(brk));
    }
    run.wall_s = wall_before + std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                             wall0).count();
    run.save(cw);
    cw.write_atomic(dir + "/checkpoint.bin");
  };
  int stopped_by = 0;  // signal number, or -1 for a requested stop
  auto upper_dz = [&](const bending::Progress& pr) { return bending::upper_dz_m(pr, s); };
  const double stop_drop = c.real("test.stop_drop"), stop_hold = c.real("test.stop_hold");
  auto after_step = [&](const bending::Progress& pr) {
    if (brk && !engine->last_breaks().empty()) {
      io::write_break_rows(brk, engine->last_breaks());
      frac.on_breaks(engine->last_breaks(), upper_dz(pr));
    }
    if (pr.phase == bending::Progress::done) return true;
    const auto act = policy.at(s.step);
    if (act != CheckpointPolicy::none) write_checkpoint();
    if (act == CheckpointPolicy::stop) stopped_by = policy.stopped_by();
    return act != CheckpointPolicy::stop;
  };
  auto on_record = [&](const bending::Record& r) {
    guard.check(r.step, r.kinetic_J, s.energy.body_work);
    // Flexural stress and strain as materials testers report them (tests_virtual/bending.hpp).
    const double sigma = bending::flexural_stress(spec, r.f_upper_N, w, h);
    const double eps = bending::flexural_strain(spec, r.dz_m, h);
    std::vector<double> row = {r.time_s, r.dz_m};
    for (double f : r.support_fz_N) row.push_back(f);
    for (double q : {r.f_upper_N, sigma, eps, r.kinetic_J, r.elastic_J}) row.push_back(q);
    if (failure) {
      row.push_back(static_cast<double>(is_static ? broken_static : s.bonds.broken()));
      row.push_back(s.energy.fracture);
    }
    csv.row(row);
    if (run.next_snap < snaps.size() &&
        r.dz_m >= snaps[run.next_snap] * spec.dz_max_m * (1 - 1e-9)) {
      snapshot(r.dz_m);
      while (run.next_snap < snaps.size() &&
             r.dz_m >= snaps[run.next_snap] * spec.dz_max_m * (1 - 1e-9))
        ++run.next_snap;
    }
    if (failure) frac.on_record(r);
    run.fit.add(r, spec.dz_max_m, failure && frac.n_broken > 0);
    const auto now = std::chrono::steady_clock::now();
    const double since = std::chrono::duration<double>(now - last_print).count();
    if (since >= (tty ? 1.0 : 30.0)) {
      const double el = std::chrono::duration<double>(now - t_load).count();
      const std::int64_t done = progress.load_steps - load_steps_at_start;
      const double rate = static_cast<double>(done) / el;
      fmt::print("{}step {:>9d}  t = {:.4g} s  dz = {:.4g} um  F = {:.4g} N  {:.3g} steps/s  ETA "
                 "{:.0f} s{}",
                 tty ? "\r" : "", r.step, r.time_s, r.dz_m * 1e6, r.f_upper_N, rate,
                 static_cast<double>(steps - progress.load_steps) / rate, tty ? "" : "\n");
      std::fflush(stdout);
      last_print = now;
    }
  };
  bending::StaticStats sst;
  if (is_static) {
    // A distributed static run gathers the whole state onto rank 0 for the records that take a
    // snapshot (tests_virtual/bending_static.hpp).
    ss.wants_state = [&](double dz) {
      return run.next_snap < snaps.size() && dz >= snaps[run.next_snap] * spec.dz_max_m * (1 - 1e-9);
    };
    try {
      sst = bending::run_static(spec, ss, m, s, progress, on_record);
    } catch (const bending::StaticStopped& e) {
      if (tty) fmt::print("\n");
      csv.close();
      std::fclose(net);
      if (brk) std::fclose(brk);
      throw Interrupted(
          interrupt_signal(), dir, e.increment,
          fmt::format("in increment {} of {} of the static solve; the static solver keeps no "
                      "checkpoint: the increments before it are in {}/force_displacement.csv, "
                      "and no result.json was written. Run the command again to solve it anew",
                      e.increment, e.total, dir));
    }
    if (quasi_static::mpi_rank() != 0) {
      // Rank 0 records and writes; here `s` may hold no particles (a distributed run).
      csv.close();
      std::fclose(net);
      if (brk) std::fclose(brk);
      return BendResult{};
    }
  } else {
    bending::run(spec, m, s, *engine, every, on_record, progress, after_step, [&] {
      if (!failure) return false;
      return frac.after_loading_step(bending::upper_force_N(s), upper_dz(progress), stop_drop,
                                     stop_hold);
    });
  }
  if (tty) fmt::print("\n");
  // A beam broken through before dz_max gets a last snapshot (force network and VTK) of its
  // broken state, where the remaining test.snapshots would have come.
  if (stopped_by == 0 && frac.stopped_by_drop > 0 && run.next_snap < snaps.size()) {
    snapshot(upper_dz(progress));
    run.next_snap = snaps.size();
  }
  if (brk) std::fclose(brk);
  if (stopped_by != 0) {
    csv.close();
    std::fclose(net);
    throw Interrupted(stopped_by, dir, s.step);
  }
  csv.close();
  std::fclose(net);
  const auto t_end = std::chrono::steady_clock::now();
  const double wall = wall_before + std::chrono::duration<double>(t_end - wall0).count();
  const double wall_steps = std::chrono::duration<double>(t_end - t_load).count();
  const std::int64_t steps_here = std::max<std::int64_t>(1, s.step - step_at_start);
  io::JsonObject extra;
  StageTimes st;
  double other = 0;
  if (is_static) {
    io::JsonObject solve;
    solve.fixed("evaluation", sst.evaluation_s, 3).fixed("assembly", sst.assembly_s, 3);
    solve.fixed("linear", sst.linear_s, 3);
    extra.text("solver", "static").integer("increments", sst.increments - 1);
    extra.integer("newton_iterations", sst.newton_iterations);
    extra.text("linear_solver", sst.linear_solver);
    extra.integer("linear_iterations", sst.linear_iterations);
    extra.integer("factorizations", sst.factorizations);
    extra.real_or_null("residual_rel", sst.residual_rel, 4);
    extra.fixed("solve_wall_time_s", sst.solve_wall_time_s, 3).object("solve_seconds", solve);
    extra.integer("processes", sst.ranks).integer("particles_held_max", sst.particles_held_max);
    extra.integer("contact_candidates", sst.contact_candidates);
    extra.boolean("huge_pages", huge_pages_advised());
    extra.text("state_hash", fmt::format("{:016x}", io::state_bits_hash(s)));
  } else {
    st = engine->stage_times();
    other = std::max(0.0, wall_steps - st.total());
    io::JsonObject stages;
    stages.fixed("integrate", st.integrate, 3).fixed("neighbors", st.neighbors, 3);
    stages.fixed("contacts", st.contacts, 3).fixed("bonds", st.bonds, 3);
    stages.fixed("gather", st.gather, 3).fixed("supports", st.supports, 3);
    stages.fixed("drift_records_other", other, 3);
    extra.text("solver", "explicit");
    extra.text("state_hash", fmt::format("{:016x}", io::state_bits_hash(s)));
    extra.fixed("steps_wall_time_s", wall_steps, 3);
    extra.fixed("steps_per_s", static_cast<double>(steps_here) / wall_steps, 1);
    extra.integer("threads", parallel::threads()).boolean("huge_pages", huge_pages_advised());
    extra.object("stage_seconds", stages);
  }
  const double per_step_us = 1e6 * wall_steps / static_cast<double>(steps_here);
  // The result record (tests_virtual/bend_run.hpp), with where the time went (approach and
  // loading steps); the bonds broken by the end (a specimen file may bring broken ones too).
  bending::SummaryInput in{&spec, &run, &strength, kn, kt, rb, ds, s.step,
                           static_cast<std::int64_t>(s.bonds.broken()), s.energy.fracture, wall,
                           version(), git_commit(), std::move(extra)};
  const bending::Summary sum = bending::summarize(in);
  const LineFit& fit = sum.fit;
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
  fmt::print("E_voigt (affine upper bound) = {:.4g} GPa\n", run.E_voigt_Pa * 1e-9);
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
             res.E_Pa * 1e-9, res.E_std_err_Pa * 1e-9, fit.slope, fit.r2, run.fit.ke_max,
             res.quasi_static ? "" : "NOT ", s.step, is_static ? "increments" : "steps", wall);
  if (is_static)
    fmt::print("static solve: {} increments, {} Newton iterations, largest residual {:.2g} of the "
               "support force; {:.2f} s (evaluation {:.2f} s, assembly {:.2f} s, linear solves "
               "{:.2f} s: {}, {} iterations, {} factorisation(s)) on {} process(es){}\n",
               sst.increments - 1, sst.newton_iterations, sst.residual_rel, sst.solve_wall_time_s,
               sst.evaluation_s, sst.assembly_s, sst.linear_s, sst.linear_solver,
               sst.linear_iterations, sst.factorizations, sst.ranks,
               sst.ranks > 1 ? fmt::format(", each holding at most {} of the {} particles",
                                           sst.particles_held_max, s.particles.size())
                             : std::string());
  else
  fmt::print("time per step {:.1f} us on {} thread(s): integrate {:.0f} %, neighbours {:.0f} %, "
             "contacts {:.0f} %, bonds {:.0f} %, gather {:.0f} %, supports and damping {:.0f} %, "
             "drift removal, records and other {:.0f} %\n",
             per_step_us, parallel::threads(), 100 * st.integrate / wall_steps,
             100 * st.neighbors / wall_steps, 100 * st.contacts / wall_steps,
             100 * st.bonds / wall_steps, 100 * st.gather / wall_steps,
             100 * st.supports / wall_steps, 100 * other / wall_steps);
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
