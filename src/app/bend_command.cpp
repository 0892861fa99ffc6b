#include "app/bend_command.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <unistd.h>

#include <fmt/format.h>

#include "analysis/force_network.hpp"
#include "analysis/particle_loads.hpp"
#include "analysis/voigt.hpp"
#include "app/generate_command.hpp"
#include "app/output_dir.hpp"
#include "app/plots.hpp"
#include "core/errors.hpp"
#include "core/version.hpp"
#include "integrate/time_step.hpp"
#include "io/csv_series.hpp"
#include "io/state_file.hpp"
#include "io/vtk.hpp"
#include "scene/bonding.hpp"
#include "scene/material_config.hpp"
#include "step/engine.hpp"
#include "tests_virtual/bending.hpp"

namespace flexdem::app {

using cfg::Dim;

cfg::Schema bend_schema() {
  cfg::Schema s;
  s.integer("threads").def(0).ge(0).doc("OpenMP threads; 0 uses OMP_NUM_THREADS or all cores.");
  add_material_keys(s, "Particle and support material (spec §1). Default: alpha-alumina.");
  s.table("contact", "Hertz–Mindlin contacts between unbonded particles (spec §2).");
  s.real("contact.restitution", Dim::none).def(0.9).gt(0).le(1).doc("Coefficient of restitution.");
  s.real("contact.friction", Dim::none).def(0.5).ge(0)
      .doc("Friction between particles during loading (spec §2 default 0.5).");
  s.boolean("contact.bonded_hertz").def(true)
      .doc("Elastic Hertz normal force between bonded particles whose physical radii overlap "
           "(spec §2); false leaves the bonds alone, for checks of the bond model.");

  s.table("specimen", "The beam.");
  s.string("specimen.source").def("file").choices({"file", "generate", "lattice"})
      .doc("\"file\": a specimen written by flexdem generate; \"generate\": generate one first "
           "from the generator config specimen.generator (into DIR/specimen); \"lattice\": a "
           "bonded lattice beam from [lattice] (the exact-beam check of spec §6).");
  s.string("specimen.file").def("").doc("Specimen file (specimen.source = \"file\"); relative "
                                        "paths are relative to the config file.");
  s.string("specimen.generator").def("")
      .doc("Generator config, as for flexdem generate (specimen.source = \"generate\"); "
           "relative paths are relative to this config file.");
  s.string_list("specimen.generator_set").def(cfg::Value(std::vector<std::string>{}))
      .doc("Overrides for the generator config, as its --set would take them, e.g. "
           "[\"seed=2\", \"specimen.n=3000\"].");
  s.vec3("specimen.box", Dim::length).def({0, 0, 0})
      .doc("Nominal size [L, w, h] used in the formulas for E; [0, 0, 0]: the specimen's own "
           "(box_m of the file; n x spacing for a lattice).");
  add_lattice_keys(s, {121, 8, 8});

  s.table("bond", "Bond parameters applied to every bond of the specimen (spec §3).");
  s.real("bond.kn", Dim::stiffness_per_area).def(1e15).gt(0).doc("Normal stiffness per area kn.");
  s.real("bond.kn_kt_ratio", Dim::none).def(1.16).gt(0).doc("kn/kt (spec §3: 1.16 in the study).");
  s.real("bond.radius", Dim::length).def(11e-6).gt(0).doc("Bond radius rb.");
  s.real("bond.lattice_max_gap", Dim::length).def(3e-6).ge(0)
      .doc("Lattice beams: bond every pair whose surface gap is at most this.");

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
           "to 0.2 keeps the beam from ringing (docs/bending.md).");
  s.boolean("test.remove_drift").def(true)
      .doc("Remove the mean x and y velocity of the particles every step (frictionless supports "
           "do not hold the beam in x and y).");
  s.real_list("test.snapshots", Dim::none).def(std::vector<double>{0.5, 1.0})
      .doc("Displacements, as fractions of test.dz_max, at which the force network and VTK "
           "snapshots are written (the first recorded point at or beyond each).");
  s.real("test.density_scale", Dim::none).def(1.0).gt(0)
      .doc("Multiplies every particle's mass and inertia (density scaling for quasi-static "
           "runs); the result records it.");

  s.table("run", "Time stepping and recording.");
  s.real_or_auto("run.dt", Dim::time).def("auto").gt(0).doc("Time step, or \"auto\".");
  s.real("run.dt_safety", Dim::none).def(0.3).gt(0).le(1).doc("Safety factor of dt = \"auto\".");
  s.integer("run.record_every").def(100).ge(1).doc("Loading steps between recorded points.");
  s.table("output", "What is written besides result.json and the CSV files.");
  s.boolean("output.plots").def(true)
      .doc("Write the PNG plots (scripts/plot_bending.py, needs /usr/bin/python3 with numpy and "
           "matplotlib) at the end of the run.");
  s.table("damping", "Optional global viscous damping.");
  s.real("damping.viscous_rate", Dim::rate).def(0.0).ge(0).doc("Mass-proportional damping rate.");
  return s;
}

namespace {

std::array<double, 3> parse_box_meta(const std::string& v) {
  std::array<double, 3> b{0, 0, 0};
  if (std::sscanf(v.c_str(), "%lf,%lf,%lf", &b[0], &b[1], &b[2]) != 3) return {0, 0, 0};
  return b;
}

}  // namespace

cfg::Config load_bend_config(const BendOptions& opt) {
  if (!opt.config_text.empty())
    return cfg::Config::from_string(opt.config_text, opt.config_name, bend_schema(),
                                    opt.overrides);
  return cfg::Config::from_file(opt.config_path, bend_schema(), opt.overrides);
}

std::string generate_specimen_for(const cfg::Config& c, const std::string& dir,
                                  const std::string& command_line) {
  GenerateOptions g;
  g.config_path = required_path(c, "specimen.generator", "specimen.source = \"generate\"");
  g.out_dir = dir;
  g.overrides = c.string_list("specimen.generator_set");
  g.force = true;
  g.command_line = command_line + " (specimen generation)";
  const int rc = generate_command(g);
  if (rc != 0)
    throw InputError(fmt::format("{}: the specimen generated from '{}' into {} does not meet the "
                                 "generator's bounds (see its summary.json); no bending test was "
                                 "run on it",
                                 c.source_name(), g.config_path, dir));
  return dir + "/specimen.state";
}

BendResult run_bend(const cfg::Config& c, const std::string& dir, bool force,
                    const std::string& command_line) {
  const auto wall0 = std::chrono::steady_clock::now();
  const std::string& src = c.source_name();
  if (c.integer("threads") > 0) omp_set_num_threads(static_cast<int>(c.integer("threads")));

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

  Model m;
  m.materials.push_back(read_material(c));
  State s;
  std::array<double, 3> box{0, 0, 0};
  const auto boxc = c.vec3("specimen.box");
  const double kn = c.real("bond.kn"), kt = kn / c.real("bond.kn_kt_ratio");
  const double rb = c.real("bond.radius");
  m.finalize_pairs(c.real("contact.restitution"), c.real("contact.friction"));
  if (c.string("specimen.source") == "lattice") {
    LatticeSpec ls = read_lattice(c);
    ls.density_kg_m3 = m.materials[0].density_kg_m3;
    add_lattice(ls, s.particles);
    for (int k = 0; k < 3; ++k) box[k] = static_cast<double>(ls.n[k]) * ls.spacing_m;
    BondSpec bs;
    bs.kn_N_m3 = kn, bs.kt_N_m3 = kt, bs.radius_m = rb, bs.rule = "gap";
    bs.max_gap_m = c.real("bond.lattice_max_gap");
    create_bonds(m, s, bs);
  } else {
    std::string path;
    if (c.string("specimen.source") == "generate") {
      prepare_output_dir(dir, force);
      path = generate_specimen_for(c, dir + "/specimen", command_line);
    } else {
      path = required_path(c, "specimen.file", "specimen.source = \"file\"");
    }
    io::StateFile f = io::read_state(path);
    s.particles = std::move(f.particles);
    s.bonds = std::move(f.bonds);
    if (f.meta.count("box_m")) box = parse_box_meta(f.meta["box_m"]);
    // The bond parameters come from this config, so one specimen serves a sweep over kn.
    for (std::size_t k = 0; k < s.bonds.size(); ++k)
      s.bonds.kn[k] = kn, s.bonds.kt[k] = kt, s.bonds.rb[k] = rb;
  }
  if (boxc[0] > 0 || boxc[1] > 0 || boxc[2] > 0) box = {boxc[0], boxc[1], boxc[2]};
  if (!(box[0] > 0 && box[1] > 0 && box[2] > 0))
    throw InputError(fmt::format("{}: the nominal specimen size is unknown: give specimen.box "
                                 "[L, w, h]",
                                 src));
  s.use_contact_radius = false;

  double xmin = 1e300, xmax = -1e300;
  for (std::size_t k = 0; k < s.particles.size(); ++k)
    xmin = std::min(xmin, s.particles.x[k]), xmax = std::max(xmax, s.particles.x[k]);
  if (-0.5 * L < xmin || 0.5 * L > xmax)
    throw InputError(fmt::format("{}: key 'test.span' = {:g} m is longer than the beam (particle "
                                 "centres span x = {:g} .. {:g} m)",
                                 src, L, xmin, xmax));
  const double ds = c.real("test.density_scale");
  for (std::size_t k = 0; k < s.particles.size(); ++k)
    s.particles.inv_mass[k] /= ds, s.particles.inv_inertia[k] /= ds;

  // Affine upper bound from the specimen's own bond list, before the supports touch it.
  m.bond_hertz = c.boolean("contact.bonded_hertz");
  const double E_voigt = voigt_bound(m, s, box[0] * box[1] * box[2]).E_x_Pa;
  bending::add_supports(spec, m, s);
  m.finalize_pairs(c.real("contact.restitution"), c.real("contact.friction"));
  m.viscous_damping_per_s = c.real("damping.viscous_rate");
  double rmin = 1e300;
  for (double r : s.particles.radius) rmin = std::min(rmin, r);
  m.neighbor_skin_m = 0.1 * rmin;
  Engine e(m, s);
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
  const auto steps = static_cast<std::int64_t>(
      std::ceil((1.0 + spec.ramp) * spec.dz_max_m / (spec.v_load_m_s * m.dt_s)));
  if (c.string("specimen.source") != "generate") prepare_output_dir(dir, force);
  write_text_atomic(dir + "/config.resolved.toml",
                    c.resolved_toml({fmt::format("flexdem {} (commit {})", version(), git_commit()),
                                     "command: " + command_line,
                                     fmt::format("dt_s resolved: {:.17g}", m.dt_s)}));
  fmt::print("flexdem bend: {} particles, {} bonds; {}-point bending, L = {:.4g} mm, a = {:.4g} "
             "mm, v = {:.3g} mm/s to {:.3g} um; dt = {:.4g} s ({} loading steps) on {} thread(s)\n",
             s.particles.size(), s.bonds.size(), spec.three_point() ? 3 : 4, L * 1e3, a * 1e3,
             spec.v_load_m_s * 1e3, spec.dz_max_m * 1e6, m.dt_s, steps, omp_get_max_threads());

  std::vector<std::string> cols = {"time_s", "dz_m"};
  for (const auto& b : m.bodies) cols.push_back(b.name + "_fz_N");
  for (const char* q : {"F_upper_N", "flexural_stress_Pa", "flexural_strain", "kinetic_J",
                        "elastic_J"})
    cols.push_back(q);
  io::CsvSeries csv(dir + "/force_displacement.csv", cols);
  const double w = box[1], h = box[2];
  std::vector<double> fit_dz, fit_f;
  // Force network and VTK snapshots at the requested displacements (spec §5).
  std::sort(snaps.begin(), snaps.end());
  std::size_t next_snap = 0;
  std::FILE* net = std::fopen((dir + "/force_network.csv").c_str(), "w");
  if (!net) throw std::runtime_error("cannot write " + dir + "/force_network.csv");
  std::fprintf(net, "dz_m,cell,x_centre_m,lower_N,middle_N,upper_N\n");
  std::vector<io::PvdEntry> pvd_p, pvd_b;
  std::vector<double> ux0(s.particles.size()), uz0(s.particles.size());
  for (std::size_t k = 0; k < s.particles.size(); ++k)
    ux0[k] = s.particles.x[k], uz0[k] = s.particles.z[k];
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
  double ke_max = 0;
  std::int64_t done = 0;
  const std::int64_t every = c.integer("run.record_every");
  const auto t_load = std::chrono::steady_clock::now();
  auto last_print = t_load;
  const bool tty = isatty(fileno(stdout));
  bending::run(spec, m, s, e, every, [&](const bending::Record& r) {
    // Flexural stress and strain as materials testers report them: 3-point sigma = 3FL/(2wh^2),
    // eps = 6 h dz / L^2; 4-point (loads at a from the supports) sigma = 3Fa/(wh^2),
    // eps = 12 h dz / (a (3L - 4a)) (the outer-fibre strain at the load-point deflection).
    const double sigma = spec.three_point() ? 3 * r.f_upper_N * L / (2 * w * h * h)
                                            : 3 * r.f_upper_N * a / (w * h * h);
    const double eps = spec.three_point() ? 6 * h * r.dz_m / (L * L)
                                          : 12 * h * r.dz_m / (a * (3 * L - 4 * a));
    std::vector<double> row = {r.time_s, r.dz_m};
    for (double f : r.support_fz_N) row.push_back(f);
    for (double q : {r.f_upper_N, sigma, eps, r.kinetic_J, r.elastic_J}) row.push_back(q);
    csv.row(row);
    if (next_snap < snaps.size() && r.dz_m >= snaps[next_snap] * spec.dz_max_m * (1 - 1e-9)) {
      snapshot(r.dz_m);
      while (next_snap < snaps.size() && r.dz_m >= snaps[next_snap] * spec.dz_max_m * (1 - 1e-9))
        ++next_snap;
    }
    if (r.dz_m >= win[0] * spec.dz_max_m * (1 - 1e-9) &&
        r.dz_m <= win[1] * spec.dz_max_m * (1 + 1e-9)) {
      fit_dz.push_back(r.dz_m), fit_f.push_back(r.f_upper_N);
      if (r.elastic_J > 0) ke_max = std::max(ke_max, r.kinetic_J / r.elastic_J);
    }
    done += every;
    const auto now = std::chrono::steady_clock::now();
    const double since = std::chrono::duration<double>(now - last_print).count();
    if (since >= (tty ? 1.0 : 30.0)) {
      const double el = std::chrono::duration<double>(now - t_load).count();
      const double rate = static_cast<double>(std::min(done, steps)) / el;
      fmt::print("{}step {:>9d}  t = {:.4g} s  dz = {:.4g} um  F = {:.4g} N  {:.3g} steps/s  ETA "
                 "{:.0f} s{}",
                 tty ? "\r" : "", r.step, r.time_s, r.dz_m * 1e6, r.f_upper_N, rate,
                 static_cast<double>(steps - std::min(done, steps)) / rate, tty ? "" : "\n");
      std::fflush(stdout);
      last_print = now;
    }
  });
  if (tty) fmt::print("\n");
  csv.close();
  std::fclose(net);
  const bending::Fit fit = bending::fit_line(fit_dz, fit_f);
  if (fit.n < 3)
    throw InputError(fmt::format("{}: the fit window holds {} recorded points; record more "
                                 "often (run.record_every) or widen test.fit_window",
                                 src, fit.n));
  const double E = bending::modulus_from_slope(spec, fit.slope, w, h);
  const double E_err = bending::modulus_from_slope(spec, fit.slope_std_err, w, h);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const std::string result = fmt::format(
      "{{\n  \"E_Pa\": {:.10g},\n  \"E_std_err_Pa\": {:.6g},\n  \"E_voigt_Pa\": {:.10g},\n  \"fit_window_m\": [{:.10g}, "
      "{:.10g}],\n  \"fit_r2\": {:.8g},\n  \"slope_N_per_m\": {:.10g},\n"
      "  \"kinetic_to_elastic_max\": {:.6g},\n  \"quasi_static\": {},\n  \"a_m\": {:.10g},\n"
      "  \"span_m\": {:.10g},\n  \"test\": \"{}-point\",\n  \"v_load_m_per_s\": {:.10g},\n"
      "  \"kn_N_per_m3\": {:.10g},\n  \"kt_N_per_m3\": {:.10g},\n  \"rb_m\": {:.10g},\n"
      "  \"w_m\": {:.10g},\n  \"h_m\": {:.10g},\n  \"density_scale\": {:.6g},\n  \"dt_s\": {:.10g},\n"
      "  \"steps\": {},\n  \"flexdem_version\": \"{}\",\n  \"git_commit\": \"{}\",\n"
      "  \"wall_time_s\": {:.3f}\n}}\n",
      E, E_err, E_voigt, win[0] * spec.dz_max_m, win[1] * spec.dz_max_m, fit.r2, fit.slope, ke_max,
      ke_max < 0.01 ? "true" : "false", a, L, spec.three_point() ? 3 : 4, spec.v_load_m_s, kn, kt,
      rb, w, h, ds, m.dt_s, s.step, version(), git_commit(), wall);
  write_text_atomic(dir + "/result.json", result);
  fmt::print("E_voigt (affine upper bound) = {:.4g} GPa\n", E_voigt * 1e-9);
  fmt::print("E = {:.4g} GPa (+- {:.2g}), slope {:.4g} N/m, r2 = {:.6f}, kinetic/elastic max "
             "{:.3g} ({}quasi-static), {} steps in {:.1f} s\n",
             E * 1e-9, E_err * 1e-9, fit.slope, fit.r2, ke_max, ke_max < 0.01 ? "" : "NOT ",
             s.step, wall);
  const bool plotted = c.boolean("output.plots") && run_plot_script("plot_bending.py", {dir});
  fmt::print("outputs in {}/: result.json, force_displacement.csv, force_network.csv, "
             "particles.pvd, bonds.pvd, config.resolved.toml\n",
             dir);
  if (plotted)
    fmt::print("plots in {}/: force_displacement.png, stress_strain.png, force_network.png, "
               "positions_xz.png\n",
               dir);
  else
    fmt::print("plots: {}\n", plot_command("plot_bending.py", {dir}));
  BendResult res;
  res.E_Pa = E, res.E_std_err_Pa = E_err, res.E_voigt_Pa = E_voigt, res.fit_r2 = fit.r2;
  res.slope_N_per_m = fit.slope, res.kinetic_to_elastic_max = ke_max;
  res.quasi_static = ke_max < 0.01;
  res.a_m = a, res.span_m = L, res.v_load_m_per_s = spec.v_load_m_s;
  res.kn_N_per_m3 = kn, res.kt_N_per_m3 = kt, res.rb_m = rb, res.dt_s = m.dt_s;
  res.density_scale = ds, res.wall_time_s = wall, res.steps = s.step;
  res.three_point = spec.three_point();
  return res;
}

int bend_command(const BendOptions& opt) {
  const cfg::Config c = load_bend_config(opt);
  run_bend(c, opt.out_dir, opt.force, opt.command_line);
  return 0;
}

}  // namespace flexdem::app
