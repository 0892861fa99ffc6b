#include "app/bend_command.hpp"

#include "core/parallel.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <limits>
#include <numbers>
#include <optional>

#include <unistd.h>

#include <fmt/format.h>

#include "analysis/energy.hpp"
#include "analysis/force_network.hpp"
#include "analysis/particle_loads.hpp"
#include "analysis/voigt.hpp"
#include "app/generate_command.hpp"
#include "app/checkpoint_policy.hpp"
#include "app/interrupt.hpp"
#include "app/resume_command.hpp"
#include "app/output_dir.hpp"
#include "app/plots.hpp"
#include "app/sweep_command.hpp"
#include "core/errors.hpp"
#include "core/version.hpp"
#include "integrate/time_step.hpp"
#include "io/checkpoint.hpp"
#include "io/checkpoint_state.hpp"
#include "io/csv_series.hpp"
#include "io/state_file.hpp"
#include "io/vtk.hpp"
#include "scene/bond_strength.hpp"
#include "scene/bonding.hpp"
#include "scene/material_config.hpp"
#include "step/engine.hpp"
#include "tests_virtual/bending.hpp"
#include "tests_virtual/specimen.hpp"

namespace flexdem::app {

using cfg::Dim;

cfg::Schema bend_schema() {
  cfg::Schema s;
  s.integer("threads").def(0).ge(0).doc("Threads; 0 uses FLEXDEM_THREADS, else OMP_NUM_THREADS, else every CPU this process may use.");
  virtual_test::add_specimen_keys(s, {121, 8, 8});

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

namespace {

/// A number for JSON: null when it is not finite (JSON has no NaN).
std::string json_number(double v, int digits) {
  return std::isfinite(v) ? fmt::format("{:.{}g}", v, digits) : "null";
}

}  // namespace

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
    g.config_path = required_path(c, "specimen.generator", "specimen.source = \"generate\"");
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

  Model m;
  virtual_test::configure_model(c, m);
  State s;
  std::array<double, 3> box{0, 0, 0};
  const double kn = c.real("bond.kn"), kt = kn / c.real("bond.kn_kt_ratio");
  const double rb = c.real("bond.radius");
  const double ds = c.real("test.density_scale");
  double E_voigt = 0, support_length = 0;
  std::vector<double> ux0, uz0;  // particle x and z at the start of the test (displacements)
  bending::Progress progress;
  // Observer data: the fit points, the quasi-static indicator, snapshots written so far.
  std::vector<double> fit_dz, fit_f;
  double ke_max = 0, wall_before = 0;
  std::size_t next_snap = 0;
  std::vector<io::PvdEntry> pvd_p, pvd_b;
  std::int64_t csv_bytes = 0, net_bytes = 0;
  // Fracture observer (docs/failure.md): the peak of the force on the upper supports and where
  // it was, the work of the supports on the beam (trapezoid of F dz over every loading step),
  // and the first break.
  struct Fracture {
    double f_max = 0, dz_at_f_max = 0, work = 0, f_prev = 0, dz_prev = 0;
    double first_break_dz = -1, first_x = 0, first_y = 0, first_z = 0;
    double n_broken = 0, ke_max_to_end = 0, stopped_by_drop = 0;
    double below_since_dz = -1;  // where the force last fell below the stop level, or -1
    double elastic_max = 0;      // largest elastic energy recorded so far [J]
    std::vector<double> pack() const {
      return {f_max,         dz_at_f_max,     work,           f_prev,  dz_prev,
              first_break_dz, first_x,        first_y,        first_z, n_broken,
              ke_max_to_end,  stopped_by_drop, below_since_dz, elastic_max};
    }
    void unpack(const std::vector<double>& v) {
      if (v.size() != 14) throw io::CheckpointError("section 'bend.fracture' is malformed");
      f_max = v[0], dz_at_f_max = v[1], work = v[2], f_prev = v[3], dz_prev = v[4];
      first_break_dz = v[5], first_x = v[6], first_y = v[7], first_z = v[8], n_broken = v[9];
      ke_max_to_end = v[10], stopped_by_drop = v[11], below_since_dz = v[12];
      elastic_max = v[13];
    }
  } frac;
  if (resume) {
    // Everything that depends on the specimen as it was at the start comes from the checkpoint.
    const io::CheckpointReader& r = *resume;
    io::load_state(r, s);
    std::vector<double> v;
    r.get("bend.box", v);
    if (v.size() != 3) throw io::CheckpointError(r.name() + ": section 'bend.box' is malformed");
    box = {v[0], v[1], v[2]};
    E_voigt = r.scalar_f64("bend.E_voigt");
    support_length = r.scalar_f64("bend.support_length");
    m.dt_s = r.scalar_f64("bend.dt");
    r.get("bend.ux0", ux0);
    r.get("bend.uz0", uz0);
    progress.phase = r.scalar_i64("bend.phase");
    progress.approach_steps = r.scalar_i64("bend.approach_steps");
    progress.load_steps = r.scalar_i64("bend.load_steps");
    r.get("bend.z0", progress.z0);
    r.get("bend.fit_dz", fit_dz);
    r.get("bend.fit_f", fit_f);
    ke_max = r.scalar_f64("bend.ke_max");
    next_snap = static_cast<std::size_t>(r.scalar_i64("bend.next_snap"));
    std::vector<double> times;
    r.get("bend.pvd_times", times);
    std::vector<std::string> tags;
    for (std::string tx = r.text("bend.pvd_tags"); !tx.empty();) {
      const auto nl = tx.find('\n');
      tags.push_back(tx.substr(0, nl));
      tx = nl == std::string::npos ? "" : tx.substr(nl + 1);
    }
    if (tags.size() != times.size() || ux0.size() != s.particles.size() ||
        uz0.size() != s.particles.size() || fit_dz.size() != fit_f.size())
      throw io::CheckpointError(r.name() + ": the bending sections disagree in size");
    for (std::size_t k = 0; k < tags.size(); ++k) {
      pvd_p.push_back({times[k], "particles_" + tags[k] + ".vtp"});
      pvd_b.push_back({times[k], "bonds_" + tags[k] + ".vtp"});
    }
    csv_bytes = r.scalar_i64("bend.csv_bytes");
    net_bytes = r.scalar_i64("bend.net_bytes");
    wall_before = r.scalar_f64("bend.wall_s");
    if (r.has("bend.fracture")) {
      std::vector<double> fv;
      r.get("bend.fracture", fv);
      frac.unpack(fv);
    }
    bending::add_support_shapes(spec, m, support_length);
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
    box = virtual_test::load_specimen(c, m, s, generated).box_m;
    const auto [xmin, xmax] = virtual_test::x_extent(s);
    if (-0.5 * L < xmin || 0.5 * L > xmax)
      throw InputError(fmt::format("{}: key 'test.span' = {:g} m is longer than the beam (particle "
                                   "centres span x = {:g} .. {:g} m)",
                                   src, L, xmin, xmax));
    virtual_test::scale_density(s, ds);
    // Affine upper bound from the specimen's own bond list, before the supports touch it.
    E_voigt = voigt_bound(m, s, box[0] * box[1] * box[2]).E_x_Pa;
    support_length = bending::add_supports(spec, m, s);
    ux0.resize(s.particles.size()), uz0.resize(s.particles.size());
    for (std::size_t k = 0; k < s.particles.size(); ++k)
      ux0[k] = s.particles.x[k], uz0[k] = s.particles.z[k];
  }
  m.finalize_pairs(c.real("contact.restitution"), c.real("contact.friction"));
  m.viscous_damping_per_s = c.real("damping.viscous_rate");
  double rmin = 1e300;
  for (double r : s.particles.radius) rmin = std::min(rmin, r);
  m.neighbor_skin_m = 0.1 * rmin;
  std::optional<Engine> engine;
  if (resume) {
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
  }
  Engine& e = *engine;
  // Energy the beam holds before the test (kinetic plus elastic, e.g. bonds balancing the
  // Hertz force of overlapping bonded spheres, released when contact.bonded_hertz = false).
  double energy0 = 0;
  if (resume) {
    energy0 = resume->scalar_f64("bend.energy0");
  } else {
    update_energy(m, s);
    energy0 = s.energy.total();
  }
  e.enable_timing(true);  // a clock read per stage: the result says where the time goes
  const std::int64_t steps = bending::loading_steps(spec, m.dt_s);
  if (!resume) {
    if (c.string("specimen.source") != "generate") {
      prepare_output_dir(dir, force);
      std::filesystem::remove(dir + "/checkpoint.bin", ec);  // an earlier run's
    }
    write_text_atomic(dir + "/config.resolved.toml", resolved(m.dt_s));
  }
  fmt::print("flexdem bend: {} particles, {} bonds; {}-point bending, L = {:.4g} mm, a = {:.4g} "
             "mm, v = {:.3g} mm/s to {:.3g} um; dt = {:.4g} s ({} loading steps) on {} thread(s)\n",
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
  const bool failure = e.workspace().bond_failure || s.bonds.broken() > 0;
  if (failure) cols.push_back("broken_bonds"), cols.push_back("fracture_J");
  std::optional<io::CsvSeries> csv_opt;
  if (resume) csv_opt.emplace(dir + "/force_displacement.csv", cols.size(), csv_bytes);
  else csv_opt.emplace(dir + "/force_displacement.csv", cols);
  io::CsvSeries& csv = *csv_opt;
  const double w = box[1], h = box[2];
  // Force network and VTK snapshots at the requested displacements (spec §5).
  std::sort(snaps.begin(), snaps.end());
  const std::string net_path = dir + "/force_network.csv";
  if (resume) io::truncate_file(net_path, net_bytes);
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
      std::fprintf(brk, "step,time_s,id_i,id_j,x_m,y_m,z_m,mode,sigma_max_Pa,tau_max_Pa,"
                        "energy_J\n");
  }
  auto write_breaks = [&] {
    for (const BondBreak& br : e.last_breaks())
      std::fprintf(brk, "%lld,%.17g,%lld,%lld,%.10g,%.10g,%.10g,%s,%.10g,%.10g,%.10g\n",
                   static_cast<long long>(br.step), br.time_s, static_cast<long long>(br.id_i),
                   static_cast<long long>(br.id_j), br.x, br.y, br.z,
                   br.mode == laws::BondFailure::tension ? "tension" : "shear",
                   br.sigma_max_Pa, br.tau_max_Pa, br.energy_J);
    std::fflush(brk);  // so that the file can be followed while the run goes on
  };
  auto snapshot = [&](double dz) {
    const ForceNetwork fnw = force_network(m, s, box);
    for (int ix = 0; ix < fnw.nx; ++ix)
      std::fprintf(net, "%.10g,%d,%.10g,%.10g,%.10g,%.10g\n", dz, ix, fnw.x_centre(ix),
                   fnw.at(0, ix), fnw.at(1, ix), fnw.at(2, ix));
    std::fflush(net);
    const std::size_t n = s.particles.size();
    std::vector<double> disp(3 * n);
    for (std::size_t k = 0; k < n; ++k) {
      disp[3 * k] = s.particles.x[k] - ux0[k];
      disp[3 * k + 1] = 0.0;
      disp[3 * k + 2] = s.particles.z[k] - uz0[k];
    }
    const std::string tag = fmt::format("{:07.0f}nm", dz * 1e9);
    io::write_particles_vtp(dir + "/particles_" + tag + ".vtp", s.particles,
                            {{"compressive_force_N", 1, compressive_force(m, s)},
                             {"displacement_xz_m", 3, disp}});
    io::write_bonds_vtp(dir + "/bonds_" + tag + ".vtp", s.particles, s.bonds);
    pvd_p.push_back({s.time_s, "particles_" + tag + ".vtp"});
    pvd_b.push_back({s.time_s, "bonds_" + tag + ".vtp"});
    io::write_pvd(dir + "/particles.pvd", pvd_p);
    io::write_pvd(dir + "/bonds.pvd", pvd_b);
  };
  const std::int64_t every = c.integer("run.record_every");
  const auto t_load = std::chrono::steady_clock::now();
  auto last_print = t_load;
  const std::int64_t load_steps_at_start = progress.load_steps, step_at_start = s.step;
  const bool tty = isatty(fileno(stdout));
  // Checkpoints: every N steps and/or every so much wall time; the run can also be told to stop
  // (with a checkpoint) at a step or after a wall time, and stops so on SIGINT / SIGTERM.
  CheckpointPolicy policy(c, s.step, wall0);
  auto write_checkpoint = [&](const bending::Progress& pr) {
    io::CheckpointWriter cw;
    cw.put_text("run.kind", "bend");
    cw.put_text("run.flexdem_version", version());
    io::save_state(cw, s);
    cw.put("bend.box", std::vector<double>{box[0], box[1], box[2]});
    cw.put_scalar("bend.E_voigt", E_voigt);
    cw.put_scalar("bend.energy0", energy0);
    cw.put_scalar("bend.support_length", support_length);
    cw.put_scalar("bend.dt", m.dt_s);
    cw.put("bend.ux0", ux0);
    cw.put("bend.uz0", uz0);
    cw.put_scalar("bend.phase", pr.phase);
    cw.put_scalar("bend.approach_steps", pr.approach_steps);
    cw.put_scalar("bend.load_steps", pr.load_steps);
    cw.put("bend.z0", pr.z0);
    cw.put("bend.fit_dz", fit_dz);
    cw.put("bend.fit_f", fit_f);
    cw.put_scalar("bend.ke_max", ke_max);
    cw.put_scalar("bend.next_snap", static_cast<std::int64_t>(next_snap));
    std::vector<double> times;
    std::string tags;
    for (const auto& pe : pvd_p) {
      times.push_back(pe.time_s);
      // "particles_<tag>.vtp" -> tag
      if (!tags.empty()) tags += '\n';
      tags += pe.file.substr(10, pe.file.size() - 14);
    }
    cw.put("bend.pvd_times", times);
    cw.put_text("bend.pvd_tags", tags);
    cw.put_scalar("bend.csv_bytes", csv.sync());
    if (std::fflush(net) != 0) throw std::runtime_error("cannot write " + net_path);
    cw.put_scalar("bend.net_bytes", static_cast<std::int64_t>(std::ftell(net)));
    if (brk) {
      if (std::fflush(brk) != 0) throw std::runtime_error("cannot write " + breaks_path);
      cw.put_scalar("bend.breaks_bytes", static_cast<std::int64_t>(std::ftell(brk)));
    }
    if (failure) cw.put("bend.fracture", frac.pack());
    cw.put_scalar("bend.wall_s",
                  wall_before + std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                              wall0).count());
    cw.write_atomic(dir + "/checkpoint.bin");
  };
  int stopped_by = 0;  // signal number, or -1 for a requested stop
  auto upper_dz = [&](const bending::Progress& pr) { return bending::upper_dz_m(pr, s); };
  const double stop_drop = c.real("test.stop_drop"), stop_hold = c.real("test.stop_hold");
  auto after_step = [&](const bending::Progress& pr) {
    if (brk && !e.last_breaks().empty()) {
      write_breaks();
      if (frac.n_broken == 0) {
        const BondBreak& b0 = e.last_breaks().front();
        frac.first_break_dz = upper_dz(pr);
        frac.first_x = b0.x, frac.first_y = b0.y, frac.first_z = b0.z;
      }
      frac.n_broken += static_cast<double>(e.last_breaks().size());
    }
    if (pr.phase == bending::Progress::done) return true;
    const auto act = policy.at(s.step);
    if (act != CheckpointPolicy::none) write_checkpoint(pr);
    if (act == CheckpointPolicy::stop) stopped_by = policy.stopped_by();
    return act != CheckpointPolicy::stop;
  };
  bending::run(spec, m, s, e, every, [&](const bending::Record& r) {
    // Energy guard: without sources the kinetic energy cannot exceed the work the supports did
    // on the beam (plus what it held at the start, ~0 for a relaxed specimen). Twice that means
    // the integration is unstable; stop before the numbers become NaN.
    if (r.kinetic_J > 2.0 * (std::max(0.0, s.energy.body_work) + energy0) + 1e-15)
      throw NumericalError(fmt::format(
          "step {}: the kinetic energy {:.3g} J exceeds twice the work the supports have done "
          "({:.3g} J) plus the energy the beam held at the start ({:.3g} J): the run is unstable; "
          "likely cause: time step too large for the stiffness (run.dt = {:.3g} s; try run.dt = "
          "\"auto\" or a smaller run.dt_safety), or overlapping input. The last checkpoint, if "
          "any, is kept",
          r.step, r.kinetic_J, s.energy.body_work, energy0, m.dt_s));
    // Flexural stress and strain as materials testers report them (tests_virtual/bending.hpp).
    const double sigma = bending::flexural_stress(spec, r.f_upper_N, w, h);
    const double eps = bending::flexural_strain(spec, r.dz_m, h);
    std::vector<double> row = {r.time_s, r.dz_m};
    for (double f : r.support_fz_N) row.push_back(f);
    for (double q : {r.f_upper_N, sigma, eps, r.kinetic_J, r.elastic_J}) row.push_back(q);
    if (failure) {
      row.push_back(static_cast<double>(s.bonds.broken()));
      row.push_back(s.energy.fracture);
    }
    csv.row(row);
    if (next_snap < snaps.size() && r.dz_m >= snaps[next_snap] * spec.dz_max_m * (1 - 1e-9)) {
      snapshot(r.dz_m);
      while (next_snap < snaps.size() && r.dz_m >= snaps[next_snap] * spec.dz_max_m * (1 - 1e-9))
        ++next_snap;
    }
    // Past the peak the elastic energy falls towards zero as the beam breaks, so the kinetic
    // energy is measured against the largest elastic energy the beam has held so far.
    if (failure) {
      frac.elastic_max = std::max(frac.elastic_max, r.elastic_J);
      if (frac.elastic_max > 0)
        frac.ke_max_to_end = std::max(frac.ke_max_to_end, r.kinetic_J / frac.elastic_max);
    }
    // With failure on, E is the modulus of the undamaged beam: the fit takes the points of its
    // window recorded before the first break.
    if (r.dz_m >= win[0] * spec.dz_max_m * (1 - 1e-9) &&
        r.dz_m <= win[1] * spec.dz_max_m * (1 + 1e-9) && !(failure && frac.n_broken > 0)) {
      fit_dz.push_back(r.dz_m), fit_f.push_back(r.f_upper_N);
      if (r.elastic_J > 0) ke_max = std::max(ke_max, r.kinetic_J / r.elastic_J);
    }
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
  }, progress, after_step, [&] {
    if (!failure) return false;
    const double f = bending::upper_force_N(s), dz = upper_dz(progress);
    frac.work += 0.5 * (f + frac.f_prev) * (dz - frac.dz_prev);
    frac.f_prev = f, frac.dz_prev = dz;
    if (f > frac.f_max) frac.f_max = f, frac.dz_at_f_max = dz;
    // Broken through: bonds have broken and the force has stayed below the stop level over a
    // further stop_hold times the displacement at the peak. The hold keeps a momentary dip (the
    // beam springing off the support as a break releases a stress wave) from ending the test.
    if (!(stop_drop > 0 && frac.n_broken > 0 && f < stop_drop * frac.f_max)) {
      frac.below_since_dz = -1;
      return false;
    }
    if (frac.below_since_dz < 0) frac.below_since_dz = dz;
    const bool dropped = dz - frac.below_since_dz >= stop_hold * frac.dz_at_f_max;
    if (dropped) frac.stopped_by_drop = 1;
    return dropped;
  });
  if (tty) fmt::print("\n");
  // A beam broken through before dz_max gets a last snapshot (force network and VTK) of its
  // broken state, where the remaining test.snapshots would have come.
  if (stopped_by == 0 && frac.stopped_by_drop > 0 && next_snap < snaps.size()) {
    snapshot(upper_dz(progress));
    next_snap = snaps.size();
  }
  if (brk) std::fclose(brk);
  if (stopped_by != 0) {
    csv.close();
    std::fclose(net);
    throw Interrupted(stopped_by, dir, s.step);
  }
  csv.close();
  std::fclose(net);
  const bending::Fit fit = bending::fit_line(fit_dz, fit_f);
  if (fit.n < 3 && !failure)
    throw InputError(fmt::format("{}: the fit window holds {} recorded points; record more "
                                 "often (run.record_every) or widen test.fit_window",
                                 src, fit.n));
  if (fit.n < 3)
    fmt::print(stderr, "flexdem bend: warning: only {} recorded points lie in test.fit_window "
                       "before the first break, too few for E (E_Pa is null); record more often "
                       "(run.record_every) or start the window earlier\n",
               fit.n);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Over the fit window; without fit points nothing was judged.
  const bool quasi_static = fit.n >= 3 && ke_max < 0.01;
  const double E = fit.n < 3 ? nan : bending::modulus_from_slope(spec, fit.slope, w, h);
  const double E_err =
      fit.n < 3 ? nan : bending::modulus_from_slope(spec, fit.slope_std_err, w, h);
  const auto t_end = std::chrono::steady_clock::now();
  const double wall = wall_before + std::chrono::duration<double>(t_end - wall0).count();
  const double wall_steps = std::chrono::duration<double>(t_end - t_load).count();
  const StageTimes& st = e.stage_times();
  const double other = std::max(0.0, wall_steps - st.total());
  const std::int64_t steps_here = std::max<std::int64_t>(1, s.step - step_at_start);
  const double per_step_us = 1e6 * wall_steps / static_cast<double>(steps_here);
  const std::string stage_json = fmt::format(
      "{{\"integrate\": {:.3f}, \"neighbors\": {:.3f}, \"contacts\": {:.3f}, \"bonds\": {:.3f}, "
      "\"gather\": {:.3f}, \"supports\": {:.3f}, \"drift_records_other\": {:.3f}}}",
      st.integrate, st.neighbors, st.contacts, st.bonds, st.gather, st.supports, other);
  std::string result = fmt::format(
      "{{\n  \"E_Pa\": {},\n  \"E_std_err_Pa\": {},\n  \"E_voigt_Pa\": {:.10g},\n  \"fit_window_m\": [{:.10g}, "
      "{:.10g}],\n  \"fit_r2\": {:.8g},\n  \"slope_N_per_m\": {:.10g},\n"
      "  \"kinetic_to_elastic_max\": {:.6g},\n  \"quasi_static\": {},\n  \"a_m\": {:.10g},\n"
      "  \"span_m\": {:.10g},\n  \"test\": \"{}-point\",\n  \"v_load_m_per_s\": {:.10g},\n"
      "  \"kn_N_per_m3\": {:.10g},\n  \"kt_N_per_m3\": {:.10g},\n  \"rb_m\": {:.10g},\n"
      "  \"w_m\": {:.10g},\n  \"h_m\": {:.10g},\n  \"density_scale\": {:.6g},\n  \"dt_s\": {:.10g},\n"
      "  \"steps\": {},\n  \"flexdem_version\": \"{}\",\n  \"git_commit\": \"{}\",\n"
      "  \"wall_time_s\": {:.3f}\n}}\n",
      json_number(E, 10), json_number(E_err, 6), E_voigt, win[0] * spec.dz_max_m, win[1] * spec.dz_max_m, fit.r2, fit.slope, ke_max,
      quasi_static ? "true" : "false", a, L, spec.three_point() ? 3 : 4, spec.v_load_m_s, kn, kt,
      rb, w, h, ds, m.dt_s, s.step, version(), git_commit(), wall);
  // Where the time went (approach and loading steps), before the closing brace.
  result.insert(result.rfind("\n}"),
                fmt::format(",\n  \"state_hash\": \"{:016x}\",\n  \"steps_wall_time_s\": {:.3f},\n"
                            "  \"steps_per_s\": {:.1f},\n  \"threads\": {},\n  \"stage_seconds\": {}",
                            io::state_bits_hash(s), wall_steps, static_cast<double>(steps_here) / wall_steps,
                            parallel::threads(), stage_json));
  // Flexural strength from the peak force (spec §8) and the outer-fibre strain at the peak, with
  // the formulas of the recorded curve; the bonds broken by the end (a specimen file may bring
  // broken ones too).
  const auto n_broken = static_cast<std::int64_t>(s.bonds.broken());
  const double sigma_f = bending::flexural_stress(spec, frac.f_max, w, h);
  const double eps_peak = bending::flexural_strain(spec, frac.dz_at_f_max, h);
  if (failure) {
    const bool from_file = strength.distribution == StrengthSpec::Distribution::file;
    auto num = [&](double v) { return from_file ? std::string("null") : json_number(v, 10); };
    const bool broke = frac.first_break_dz >= 0;
    result.insert(
        result.rfind("\n}"),
        fmt::format(",\n  \"strength_distribution\": \"{}\",\n  \"sigma_c_Pa\": {},\n"
                    "  \"tau_c_Pa\": {},\n  \"F_max_N\": {:.10g},\n  \"dz_at_F_max_m\": {:.10g},\n"
                    "  \"flexural_strength_Pa\": {:.10g},\n  \"strain_at_peak\": {:.10g},\n"
                    "  \"n_broken_bonds\": {},\n  \"first_break_m\": {},\n"
                    "  \"first_break_position_m\": {},\n  \"work_of_fracture_J_per_m2\": {:.10g},\n"
                    "  \"fracture_energy_J\": {:.10g},\n  \"kinetic_to_elastic_max_to_end\": {:.6g},\n"
                    "  \"stopped_by\": \"{}\"",
                    to_string(strength.distribution), num(strength.sigma_c_Pa),
                    num(strength.tau_c_Pa), frac.f_max, frac.dz_at_f_max, sigma_f, eps_peak,
                    n_broken, broke ? fmt::format("{:.10g}", frac.first_break_dz) : "null",
                    broke ? fmt::format("[{:.10g}, {:.10g}, {:.10g}]", frac.first_x, frac.first_y,
                                        frac.first_z)
                          : "null",
                    frac.work / (w * h), s.energy.fracture, frac.ke_max_to_end,
                    frac.stopped_by_drop > 0 ? "force_drop" : "dz_max"));
  }
  write_text_atomic(dir + "/result.json", result);
  fmt::print("E_voigt (affine upper bound) = {:.4g} GPa\n", E_voigt * 1e-9);
  if (failure)
    fmt::print("fracture: F_max = {:.4g} N at dz = {:.4g} um, flexural strength {:.4g} MPa; {} "
               "bonds broken{}; stopped at {}\n",
               frac.f_max, frac.dz_at_f_max * 1e6, sigma_f * 1e-6,
               static_cast<std::int64_t>(frac.n_broken),
               frac.first_break_dz >= 0
                   ? fmt::format(", the first at dz = {:.4g} um", frac.first_break_dz * 1e6)
                   : std::string(),
               frac.stopped_by_drop > 0 ? "the force drop" : "test.dz_max");
  fmt::print("E = {:.4g} GPa (+- {:.2g}), slope {:.4g} N/m, r2 = {:.6f}, kinetic/elastic max "
             "{:.3g} ({}quasi-static), {} steps in {:.1f} s\n",
             E * 1e-9, E_err * 1e-9, fit.slope, fit.r2, ke_max, quasi_static ? "" : "NOT ",
             s.step, wall);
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
  BendResult res;
  res.E_Pa = E, res.E_std_err_Pa = E_err, res.E_voigt_Pa = E_voigt, res.fit_r2 = fit.r2;
  res.slope_N_per_m = fit.slope, res.kinetic_to_elastic_max = ke_max;
  res.quasi_static = quasi_static;
  res.a_m = a, res.span_m = L, res.v_load_m_per_s = spec.v_load_m_s;
  res.kn_N_per_m3 = kn, res.kt_N_per_m3 = kt, res.rb_m = rb, res.dt_s = m.dt_s;
  res.density_scale = ds, res.wall_time_s = wall, res.steps = s.step;
  res.three_point = spec.three_point();
  if (failure) {
    res.fracture = true;
    res.F_max_N = frac.f_max;
    res.flexural_strength_Pa = sigma_f;
    res.strain_at_peak = eps_peak;
    res.work_of_fracture_J_per_m2 = frac.work / (w * h);
    res.n_broken_bonds = n_broken;
  }
  return res;
}

int bend_command(const BendOptions& opt) {
  const cfg::Config c = load_bend_config(opt);
  install_interrupt_handlers();
  run_bend(c, opt.out_dir, opt.force, opt.command_line);
  return 0;
}

BendResult read_bend_result(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string j = ss.str();
  auto num = [&](const char* key) {
    const std::string k = std::string("\"") + key + "\": ";
    const auto p = j.find(k);
    if (p == std::string::npos)
      throw InputError(fmt::format("{}: no key '{}' (not a flexdem bend result?)", path, key));
    // null (JSON has no NaN): a value that could not be computed, e.g. E without fit points.
    if (j.compare(p + k.size(), 4, "null") == 0) return std::numeric_limits<double>::quiet_NaN();
    return std::strtod(j.c_str() + p + k.size(), nullptr);
  };
  BendResult r;
  r.E_Pa = num("E_Pa"), r.E_std_err_Pa = num("E_std_err_Pa"), r.E_voigt_Pa = num("E_voigt_Pa");
  r.fit_r2 = num("fit_r2"), r.slope_N_per_m = num("slope_N_per_m");
  r.kinetic_to_elastic_max = num("kinetic_to_elastic_max");
  r.quasi_static = j.find("\"quasi_static\": true") != std::string::npos;
  r.a_m = num("a_m"), r.span_m = num("span_m"), r.v_load_m_per_s = num("v_load_m_per_s");
  r.kn_N_per_m3 = num("kn_N_per_m3"), r.kt_N_per_m3 = num("kt_N_per_m3"), r.rb_m = num("rb_m");
  r.dt_s = num("dt_s"), r.density_scale = num("density_scale"), r.wall_time_s = num("wall_time_s");
  r.steps = static_cast<std::int64_t>(num("steps"));
  r.three_point = j.find("\"test\": \"3-point\"") != std::string::npos;
  if (j.find("\"F_max_N\": ") != std::string::npos) {
    r.fracture = true;
    r.F_max_N = num("F_max_N"), r.flexural_strength_Pa = num("flexural_strength_Pa");
    r.strain_at_peak = num("strain_at_peak");
    r.work_of_fracture_J_per_m2 = num("work_of_fracture_J_per_m2");
    r.n_broken_bonds = static_cast<std::int64_t>(num("n_broken_bonds"));
  }
  return r;
}

}  // namespace flexdem::app
