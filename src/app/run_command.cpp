#include "app/run_command.hpp"

#include "core/parallel.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <numbers>

#include <fmt/format.h>

#include "analysis/energy.hpp"
#include "analysis/particle_loads.hpp"
#include "app/output_dir.hpp"
#include "app/scene_config.hpp"
#include "core/errors.hpp"
#include "core/version.hpp"
#include "integrate/time_step.hpp"
#include "io/config.hpp"
#include "io/csv_series.hpp"
#include "io/json_writer.hpp"
#include "io/breaks_csv.hpp"
#include "io/state_file.hpp"
#include "io/vtk.hpp"
#include "step/engine.hpp"

namespace flexdem::app {

namespace {

std::vector<std::string> series_columns(const Model& m, bool failure) {
  std::vector<std::string> c = {"step", "time_s"};
  for (const auto& b : m.bodies)
    for (const char* q : {"x_m", "y_m", "z_m", "fx_N", "fy_N", "fz_N", "tx_Nm", "ty_Nm", "tz_Nm"})
      c.push_back(b.name + "_" + q);
  for (const char* q : {"kinetic_J", "bond_elastic_J", "contact_elastic_J", "dissipated_J",
                        "body_work_J", "energy_balance_J"})
    c.push_back(q);
  // With failure: the bonds broken so far, and the energy they took with them.
  if (failure) c.push_back("broken_bonds"), c.push_back("fracture_J");
  return c;
}

std::vector<double> series_row(const State& s, bool failure) {
  std::vector<double> v = {static_cast<double>(s.step), s.time_s};
  for (const auto& b : s.bodies)
    for (double q : {b.position.x, b.position.y, b.position.z, b.force.x, b.force.y, b.force.z,
                     b.torque.x, b.torque.y, b.torque.z})
      v.push_back(q);
  const Energy& e = s.energy;
  const double kin = e.kinetic_translational + e.kinetic_rotational;
  v.push_back(kin);
  v.push_back(e.bond_elastic);
  v.push_back(e.contact_elastic);
  v.push_back(e.dissipated);
  v.push_back(e.body_work);
  // Stored + dissipated (+ taken by broken bonds) - work done on the system: zero up to the
  // integration error.
  v.push_back(e.total() + e.dissipated + e.fracture - e.body_work);
  if (failure) v.push_back(static_cast<double>(s.bonds.broken())), v.push_back(e.fracture);
  return v;
}

struct Snapshots {
  std::string dir;
  std::vector<io::PvdEntry> particles, bonds;
  void write(const Model& m, const State& s) {
    const std::string stem = fmt::format("{:09d}", s.step);
    const std::string pf = "particles_" + stem + ".vtp", bf = "bonds_" + stem + ".vtp";
    const std::vector<double> fc = compressive_force(m, s);
    io::write_particles_vtp(dir + "/" + pf, s.particles, {{"compressive_force_N", 1, fc}});
    io::write_bonds_vtp(dir + "/" + bf, s.particles, s.bonds);
    particles.push_back({s.time_s, pf});
    bonds.push_back({s.time_s, bf});
    io::write_pvd(dir + "/particles.pvd", particles);
    io::write_pvd(dir + "/bonds.pvd", bonds);
  }
};

}  // namespace

int run_command(const RunOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  // 1. Everything the input can get wrong is checked before any output exists.
  const cfg::Schema schema = scene_schema();
  const cfg::Config c =
      opt.config_path.empty()
          ? cfg::Config::from_string(opt.config_text, opt.config_name, schema, opt.overrides)
          : cfg::Config::from_file(opt.config_path, schema, opt.overrides);
  Scene sc = build_scene(read_scene(c));
  Model& m = sc.model;
  State& s = sc.state;
  if (sc.run.threads > 0) parallel::set_threads(sc.run.threads);
  const int threads = parallel::threads();

  Engine engine(m, s);
  if (sc.run.dt_auto) {
    const TimeStepEstimate est = estimate_time_step(m, s, sc.run.dt_safety, sc.run.overlap_ref);
    if (!std::isfinite(est.dt_s))
      throw InputError(fmt::format("{}: run.dt = \"auto\" found nothing to bound the time step "
                                   "(no bonds, contacts or bodies); give run.dt explicitly",
                                   c.source_name()));
    m.dt_s = est.dt_s;
    fmt::print("time step: auto, dt = {:.4g} s = {} x {:.4g} s critical (limited by {}; bonds: "
               "translation {:.3g} s, rotation {:.3g} s; contacts {:.3g} s; supports {:.3g} s)\n",
               m.dt_s, sc.run.dt_safety, est.critical_s, est.limiting, est.bond_translational_s,
               est.bond_rotational_s, est.contact_s, est.body_s);
  } else {
    fmt::print("time step: dt = {:.4g} s (fixed)\n", m.dt_s);
  }
  std::int64_t steps = sc.run.steps;
  if (steps < 0) steps = static_cast<std::int64_t>(std::ceil(sc.run.duration_s / m.dt_s));

  prepare_output_dir(opt.out_dir, opt.force);
  const std::string dir = opt.out_dir;
  write_text_atomic(dir + "/config.resolved.toml",
                    c.resolved_toml({fmt::format("flexdem {} (commit {})", version(), git_commit()),
                                     "command: " + opt.command_line,
                                     fmt::format("threads: {}", threads),
                                     fmt::format("dt_s resolved: {:.17g}", m.dt_s)}));
  fmt::print("flexdem {} (commit {}): {}; {} steps of {:.4g} s on {} thread(s)\n", version(),
             git_commit(), sc.description, steps, m.dt_s, threads);

  // Bond failure ([strength], docs/failure.md): breaks.csv and two more series columns.
  const bool failure = engine.workspace().bond_failure || s.bonds.broken() > 0;
  io::CsvSeries series(dir + "/series.csv", series_columns(m, failure));
  std::FILE* brk = nullptr;
  if (failure) {
    brk = std::fopen((dir + "/breaks.csv").c_str(), "w");
    if (!brk) throw std::runtime_error("cannot write " + dir + "/breaks.csv");
    std::fputs(io::kBreaksCsvHeader, brk);
  }
  Snapshots snaps{dir, {}, {}};
  update_energy(m, s);
  series.row(series_row(s, failure));
  snaps.write(m, s);

  const std::int64_t report_every = std::max<std::int64_t>(1, steps / 10);
  for (std::int64_t k = 1; k <= steps; ++k) {
    if (s.use_contact_radius && s.time_s >= sc.run.radius_switch_time_s)
      engine.set_use_contact_radius(false);
    engine.step();
    if (brk && !engine.last_breaks().empty()) io::write_break_rows(brk, engine.last_breaks());
    if (s.step % sc.run.series_every == 0 || k == steps) {
      update_energy(m, s);
      series.row(series_row(s, failure));
    }
    if (sc.run.vtk_every > 0 && s.step % sc.run.vtk_every == 0 && k != steps) snaps.write(m, s);
    if (k % report_every == 0)
      fmt::print("  step {:>9d}  t = {:.4g} s  ({:.0f}%)\n", s.step, s.time_s,
                 100.0 * static_cast<double>(k) / static_cast<double>(steps));
  }
  series.close();
  if (brk) std::fclose(brk);
  snaps.write(m, s);

  io::StateFile f;
  f.particles = s.particles;
  f.bonds = s.bonds;
  f.time_s = s.time_s;
  f.step = s.step;
  f.use_contact_radius = s.use_contact_radius;
  f.meta["flexdem_version"] = version();
  f.meta["git_commit"] = git_commit();
  io::write_state(dir + "/final.state", f);

  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const std::string hash = hash_hex(state_hash(s));
  io::JsonObject energy;
  energy.real("kinetic", s.energy.kinetic_translational + s.energy.kinetic_rotational, 17);
  energy.real("bond_elastic", s.energy.bond_elastic, 17);
  energy.real("contact_elastic", s.energy.contact_elastic, 17);
  energy.real("dissipated", s.energy.dissipated, 17).real("body_work", s.energy.body_work, 17);
  energy.real("fracture", s.energy.fracture, 17);
  io::JsonObject j;
  j.text("flexdem_version", version()).text("git_commit", git_commit());
  j.integer("n_particles", s.particles.size()).integer("n_bonds", s.bonds.size());
  j.integer("steps", s.step).real("dt_s", m.dt_s, 17).real("time_s", s.time_s, 17);
  j.integer("threads", threads).text("state_hash", hash).object("energy_J", energy);
  j.integer("n_broken_bonds", s.bonds.broken()).fixed("wall_time_s", wall, 3);
  const std::string summary = j.str();
  write_text_atomic(dir + "/summary.json", summary);
  fmt::print("done: {} steps in {:.2f} s wall ({:.3g} steps/s); state hash {}\n", s.step, wall,
             static_cast<double>(steps) / wall, hash);

  if (failure) fmt::print("bonds broken: {} (breaks.csv)\n", s.bonds.broken());
  fmt::print("outputs in {}/: series.csv, {}particles.pvd, bonds.pvd, final.state, summary.json, "
             "config.resolved.toml\n",
             dir, failure ? "breaks.csv, " : "");
  return 0;
}

}  // namespace flexdem::app
