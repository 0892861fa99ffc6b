#include "app/compress_command.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "analysis/energy.hpp"
#include "analysis/energy_guard.hpp"
#include "analysis/line_fit.hpp"
#include "analysis/voigt.hpp"
#include "app/output_dir.hpp"
#include "app/plots.hpp"
#include "app/specimen_config.hpp"
#include "core/errors.hpp"
#include "core/parallel.hpp"
#include "core/version.hpp"
#include "integrate/time_step.hpp"
#include "io/checkpoint_state.hpp"
#include "io/csv_series.hpp"
#include "io/json_writer.hpp"
#include "step/engine.hpp"
#include "tests_virtual/compression.hpp"

namespace flexdem::app {

using cfg::Dim;

cfg::Schema compress_schema() {
  cfg::Schema s;
  s.integer("threads").def(0).ge(0).doc("Threads; 0 uses FLEXDEM_THREADS, else OMP_NUM_THREADS, else every CPU this process may use.");
  add_specimen_keys(s, {61, 6, 6});

  s.table("test", "The uniaxial test along x (docs/compression.md).");
  s.string("test.mode").def("compression").choices({"compression", "tension"})
      .doc("Push the grips together or pull them apart; stress and strain are positive in the "
           "direction of the test.");
  s.real("test.strain_max", Dim::none).def(5e-4).gt(0).lt(0.5)
      .doc("Nominal strain at the end: the grips' relative travel over the distance between "
           "their inner particle layers.");
  s.real("test.v_load", Dim::velocity).def(10e-3).gt(0).doc("Speed of each grip.");
  s.real("test.ramp", Dim::none).def(0.1).ge(0).lt(1)
      .doc("Fraction of the travel over which the grips' speed rises smoothly (half cosine) from "
           "0 to test.v_load; 0 starts at full speed.");
  s.real("test.grip", Dim::length).def(0.0).ge(0)
      .doc("Thickness of each grip: the particles whose centres lie this close to an end of the "
           "beam move with the grip (prescribed); 0: two mean particle diameters.");
  s.real("test.gauge", Dim::none).def(0.5).gt(0).lt(1)
      .doc("Extensometer gauge length as a fraction of the beam's length, centred: the strain is "
           "measured between the free particles at its two marks.");
  s.real_list("test.fit_window", Dim::none).def(std::vector<double>{0.3, 1.0})
      .doc("Fit window [start, end] as fractions of test.strain_max (nominal strain).");
  s.real("test.density_scale", Dim::none).def(1.0).gt(0)
      .doc("Multiplies every particle's mass and inertia (density scaling); the result records it.");

  s.table("run", "Time stepping and recording.");
  s.real_or_auto("run.dt", Dim::time).def("auto").gt(0).doc("Time step, or \"auto\".");
  s.real("run.dt_safety", Dim::none).def(0.7).gt(0).le(1)
      .doc("Safety factor of dt = \"auto\" on the engine's critical-step bound.");
  s.integer("run.record_every").def(100).ge(1).doc("Loading steps between recorded points.");
  s.table("output", "What is written besides result.json and stress_strain.csv.");
  s.boolean("output.plots").def(true)
      .doc("Write stress_strain.png (scripts/plot_compression.py, needs /usr/bin/python3 with "
           "numpy and matplotlib) at the end of the run.");
  s.table("damping", "Optional global viscous damping.");
  s.real("damping.viscous_rate", Dim::rate).def(0.0).ge(0).doc("Mass-proportional damping rate.");
  return s;
}

CompressResult run_compress(const cfg::Config& c, const std::string& dir, bool force,
                            const std::string& command_line) {
  const auto wall0 = std::chrono::steady_clock::now();
  const std::string& src = c.source_name();
  if (c.integer("threads") > 0) parallel::set_threads(static_cast<int>(c.integer("threads")));
  if (c.string("specimen.source") == "generate")
    throw InputError(fmt::format(
        "{}: key 'specimen.source' = \"generate\": flexdem compress takes a lattice or a "
        "specimen file; generate the specimen with `flexdem generate` first and give its "
        "specimen.state as specimen.file",
        src));
  if (c.string("strength.distribution") != "none")
    throw InputError(fmt::format(
        "{}: key 'strength.distribution' = \"{}\": flexdem compress measures the modulus and "
        "does not report bond failure; use flexdem bend for strengths (docs/failure.md)",
        src, c.string("strength.distribution")));
  compression::Spec spec;
  spec.tension = c.string("test.mode") == "tension";
  spec.strain_max = c.real("test.strain_max");
  spec.v_load_m_s = c.real("test.v_load");
  spec.ramp = c.real("test.ramp");
  spec.grip_m = c.real("test.grip");
  spec.gauge = c.real("test.gauge");
  const std::vector<double> win = c.real_list("test.fit_window");
  if (win.size() != 2 || !(win[0] >= 0 && win[0] < win[1] && win[1] <= 1))
    throw InputError(fmt::format("{}: key 'test.fit_window' must be [start, end] with 0 <= start "
                                 "< end <= 1 (fractions of test.strain_max)",
                                 src));

  Model m;
  const virtual_test::SpecimenSpec specimen = read_specimen(c);
  virtual_test::configure_model(specimen, m);
  State s;
  const virtual_test::Specimen sp = virtual_test::load_specimen(specimen, m, s);
  const auto& box = sp.box_m;
  const double w = box[1], h = box[2];
  virtual_test::scale_density(s, c.real("test.density_scale"));
  const double E_voigt = voigt_bound(m, s, box[0] * box[1] * box[2]).E_x_Pa;
  compression::Layout lay;
  try {
    lay = compression::setup(spec, s, w, h);
  } catch (const std::invalid_argument& e) {
    throw InputError(fmt::format("{}: {}", src, e.what()));
  }
  m.viscous_damping_per_s = c.real("damping.viscous_rate");
  double rmin = 1e300;
  for (double r : s.particles.radius) rmin = std::min(rmin, r);
  m.neighbor_skin_m = 0.1 * rmin;
  Engine e(m, s);
  if (c.is_auto("run.dt")) {
    const TimeStepEstimate est = estimate_time_step(m, s, c.real("run.dt_safety"), 0.01);
    m.dt_s = est.dt_s;
    fmt::print("time step: auto, dt = {:.4g} s = {} x {:.4g} s critical (limited by {})\n",
               m.dt_s, est.safety, est.critical_s, est.limiting);
  } else {
    m.dt_s = c.real("run.dt");
  }
  update_energy(m, s);
  // Stops an unstable integration (analysis/energy_guard.hpp); the grips do the work.
  const EnergyGuard guard{s.energy.total(), m.dt_s, "grips", ""};
  const std::int64_t steps = compression::loading_steps(spec, lay, m.dt_s);
  prepare_output_dir(dir, force);
  write_text_atomic(dir + "/config.resolved.toml",
                    c.resolved_toml({fmt::format("flexdem {} (commit {})", version(), git_commit()),
                                     "command: " + command_line,
                                     fmt::format("dt_s resolved: {:.17g}", m.dt_s)}));
  const char* mode = spec.tension ? "tension" : "compression";
  fmt::print("flexdem compress: {} particles, {} bonds; uniaxial {} along x to strain {:.3g}, "
             "grips {} + {} particles {:.4g} mm apart, gauge {:.4g} mm; v = {:.3g} mm/s, dt = "
             "{:.4g} s ({} steps) on {} thread(s)\n",
             s.particles.size(), s.bonds.size(), mode, spec.strain_max, lay.left.size(),
             lay.right.size(), lay.grip_length_m * 1e3,
             (lay.gauge_x0_right - lay.gauge_x0_left) * 1e3, spec.v_load_m_s * 1e3, m.dt_s, steps,
             parallel::threads());

  io::CsvSeries csv(dir + "/stress_strain.csv",
                    {"time_s", "strain_nominal", "strain_gauge", "stress_Pa", "F_left_N",
                     "F_right_N", "kinetic_J", "elastic_J"});
  std::vector<double> fit_eps, fit_sig;
  double ke_max = 0, stress_end = 0;
  const bool tty = isatty(fileno(stdout));
  auto last_print = std::chrono::steady_clock::now();
  compression::Progress pr;
  compression::run(spec, lay, m, s, e, c.integer("run.record_every"),
                   [&](const compression::Record& r) {
    guard.check(r.step, r.kinetic_J, s.energy.body_work);
    csv.row({r.time_s, r.strain_nominal, r.strain_gauge, r.stress_Pa, r.f_left_N, r.f_right_N,
             r.kinetic_J, r.elastic_J});
    stress_end = r.stress_Pa;
    if (r.strain_nominal >= win[0] * spec.strain_max * (1 - 1e-9) &&
        r.strain_nominal <= win[1] * spec.strain_max * (1 + 1e-9)) {
      fit_eps.push_back(r.strain_gauge), fit_sig.push_back(r.stress_Pa);
      if (r.elastic_J > 0) ke_max = std::max(ke_max, r.kinetic_J / r.elastic_J);
    }
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - last_print).count() >= (tty ? 1.0 : 30.0)) {
      fmt::print("{}step {:>9d}  strain {:.4g}  stress {:.4g} MPa{}", tty ? "\r" : "", r.step,
                 r.strain_gauge, r.stress_Pa * 1e-6, tty ? "" : "\n");
      std::fflush(stdout);
      last_print = now;
    }
  }, pr);
  if (tty) fmt::print("\n");
  csv.close();
  const LineFit fit = fit_line(fit_eps, fit_sig);
  if (fit.n < 3)
    throw InputError(fmt::format("{}: the fit window holds {} recorded points; record more "
                                 "often (run.record_every) or widen test.fit_window",
                                 src, fit.n));
  const bool quasi_static = ke_max < 0.01;
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  io::JsonObject j;
  j.real_or_null("E_Pa", fit.slope, 10).real_or_null("E_std_err_Pa", fit.slope_std_err, 6);
  j.real("E_voigt_Pa", E_voigt, 10).reals("fit_window", {win[0], win[1]}, 10);
  j.real("fit_r2", fit.r2, 8).real("kinetic_to_elastic_max", ke_max, 6);
  j.boolean("quasi_static", quasi_static).text("test", mode);
  j.real("strain_max", spec.strain_max, 10).real("stress_end_Pa", stress_end, 10);
  j.real("v_load_m_per_s", spec.v_load_m_s, 10).real("grip_length_m", lay.grip_length_m, 10);
  j.real("gauge_length_m", lay.gauge_x0_right - lay.gauge_x0_left, 10);
  j.put("grip_particles", fmt::format("[{}, {}]", lay.left.size(), lay.right.size()));
  j.real("w_m", w, 10).real("h_m", h, 10);
  j.real("kn_N_per_m3", sp.kn_N_m3, 10).real("kt_N_per_m3", sp.kt_N_m3, 10).real("rb_m", sp.rb_m, 10);
  j.real("density_scale", c.real("test.density_scale"), 6).real("dt_s", m.dt_s, 10);
  j.integer("steps", s.step).text("state_hash", fmt::format("{:016x}", io::state_bits_hash(s)));
  j.integer("threads", parallel::threads());
  j.text("flexdem_version", version()).text("git_commit", git_commit()).fixed("wall_time_s", wall, 3);
  const std::string result = j.str();
  write_text_atomic(dir + "/result.json", result);
  fmt::print("E = {:.4g} GPa (+- {:.2g}), r2 = {:.6f}, E_voigt (affine upper bound) = {:.4g} GPa, "
             "kinetic/elastic max {:.3g} ({}quasi-static), {} steps in {:.1f} s\n",
             fit.slope * 1e-9, fit.slope_std_err * 1e-9, fit.r2, E_voigt * 1e-9, ke_max,
             quasi_static ? "" : "NOT ", s.step, wall);
  const bool plotted = c.boolean("output.plots") && run_plot_script("plot_compression.py", {dir});
  fmt::print("outputs in {}/: result.json, stress_strain.csv, config.resolved.toml{}\n", dir,
             plotted ? ", stress_strain.png" : "");
  if (!plotted) fmt::print("plots: {}\n", plot_command("plot_compression.py", {dir}));
  CompressResult res;
  res.E_Pa = fit.slope, res.E_std_err_Pa = fit.slope_std_err, res.E_voigt_Pa = E_voigt;
  res.fit_r2 = fit.r2, res.kinetic_to_elastic_max = ke_max, res.quasi_static = quasi_static;
  res.stress_end_Pa = stress_end, res.dt_s = m.dt_s, res.steps = s.step;
  return res;
}

int compress_command(const CompressOptions& opt) {
  const cfg::Config c = cfg::Config::from_file(opt.config_path, compress_schema(), opt.overrides);
  run_compress(c, opt.out_dir, opt.force, opt.command_line);
  return 0;
}

}  // namespace flexdem::app
