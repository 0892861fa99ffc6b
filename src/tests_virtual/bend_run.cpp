#include "tests_virtual/bend_run.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include <fmt/format.h>

#include "analysis/energy_guard.hpp"
#include "analysis/voigt.hpp"
#include "core/errors.hpp"
#include "core/version.hpp"
#include "io/checkpoint_state.hpp"
#include "io/json_writer.hpp"
#include "tests_virtual/bend_outputs.hpp"

namespace flexdem::bending {

void FitObserver::add(const Record& r, double dz_max_m, bool broken) {
  if (r.dz_m >= window[0] * dz_max_m * (1 - 1e-9) && r.dz_m <= window[1] * dz_max_m * (1 + 1e-9) &&
      !broken) {
    dz_m.push_back(r.dz_m), f_N.push_back(r.f_upper_N);
    if (r.elastic_J > 0) ke_max = std::max(ke_max, r.kinetic_J / r.elastic_J);
  }
}

void FractureObserver::on_breaks(const std::vector<BondBreak>& breaks, double dz_m) {
  if (breaks.empty()) return;
  if (n_broken == 0) {
    const BondBreak& b0 = breaks.front();
    first_break_dz = dz_m;
    first_x = b0.x, first_y = b0.y, first_z = b0.z;
  }
  n_broken += static_cast<double>(breaks.size());
}

void FractureObserver::on_record(const Record& r) {
  elastic_max = std::max(elastic_max, r.elastic_J);
  if (elastic_max > 0) ke_max_to_end = std::max(ke_max_to_end, r.kinetic_J / elastic_max);
}

void FractureObserver::track(double f, double dz) {
  // The work by the trapezoid of F dz (a static run's snap-back branch, dz falling, counts
  // negative), and the peak.
  work += 0.5 * (f + f_prev) * (dz - dz_prev);
  f_prev = f, dz_prev = dz;
  if (f > f_max) f_max = f, dz_at_f_max = dz;
}

bool FractureObserver::after_loading_step(double f, double dz, double stop_drop,
                                          double stop_hold) {
  track(f, dz);
  if (!(stop_drop > 0 && n_broken > 0 && f < stop_drop * f_max)) {
    below_since_dz = -1;
    return false;
  }
  if (below_since_dz < 0) below_since_dz = dz;
  const bool dropped = dz - below_since_dz >= stop_hold * dz_at_f_max;
  if (dropped) stopped_by_drop = 1;
  return dropped;
}

bool FractureObserver::after_equilibrium(double f, double dz, double stop_drop) {
  track(f, dz);
  // Below the furthest position reached, the path is the snap-back branch: under displacement
  // control the beam would stand at dz_reached, where the bond now at its strength is past it,
  // and break in a cascade. Its force there, not the branch's, is what the stop level means.
  const double fc = control_force_N(f, dz);
  dz_reached = std::max(dz_reached, dz);
  const bool dropped = stop_drop > 0 && n_broken > 0 && fc < stop_drop * f_max;
  if (dropped) stopped_by_drop = 1;
  return dropped;
}

bool FractureObserver::confirm_end(double f_at_reach, double stop_drop) {
  const bool dropped = f_at_reach < stop_drop * f_max;
  stopped_by_drop = dropped ? 1 : 0;
  return dropped;
}

std::vector<double> FractureObserver::pack() const {
  return {f_max,          dz_at_f_max, work,    f_prev,   dz_prev,        first_break_dz, first_x,
          first_y,        first_z,     n_broken, ke_max_to_end, stopped_by_drop, below_since_dz,
          elastic_max,    dz_reached};
}

void FractureObserver::unpack(const std::vector<double>& v) {
  // (14 values: a checkpoint written before dz_reached was kept, by an explicit run, where it
  // is not used.)
  if (v.size() != 15 && v.size() != 14)
    throw io::CheckpointError("section 'bend.fracture' is malformed");
  f_max = v[0], dz_at_f_max = v[1], work = v[2], f_prev = v[3], dz_prev = v[4];
  first_break_dz = v[5], first_x = v[6], first_y = v[7], first_z = v[8], n_broken = v[9];
  ke_max_to_end = v[10], stopped_by_drop = v[11], below_since_dz = v[12];
  elastic_max = v[13];
  dz_reached = v.size() == 15 ? v[14] : std::max(dz_prev, dz_at_f_max);
}

void RunState::save(io::CheckpointWriter& cw) const {
  cw.put("bend.box", std::vector<double>{box_m[0], box_m[1], box_m[2]});
  cw.put_scalar("bend.E_voigt", E_voigt_Pa);
  cw.put_scalar("bend.energy0", energy0_J);
  cw.put_scalar("bend.support_length", support_length_m);
  cw.put_scalar("bend.dt", dt_s);
  cw.put("bend.ux0", ux0);
  cw.put("bend.uz0", uz0);
  cw.put_scalar("bend.phase", progress.phase);
  cw.put_scalar("bend.approach_steps", progress.approach_steps);
  cw.put_scalar("bend.load_steps", progress.load_steps);
  cw.put("bend.z0", progress.z0);
  cw.put("bend.fit_dz", fit.dz_m);
  cw.put("bend.fit_f", fit.f_N);
  cw.put_scalar("bend.ke_max", fit.ke_max);
  cw.put_scalar("bend.next_snap", static_cast<std::int64_t>(next_snap));
  cw.put("bend.pvd_times", pvd_times);
  std::string tags;
  for (const std::string& t : pvd_tags) {
    if (!tags.empty()) tags += '\n';
    tags += t;
  }
  cw.put_text("bend.pvd_tags", tags);
  cw.put_scalar("bend.csv_bytes", csv_bytes);
  cw.put_scalar("bend.net_bytes", net_bytes);
  if (breaks_bytes >= 0) cw.put_scalar("bend.breaks_bytes", breaks_bytes);
  if (failure) cw.put("bend.fracture", fracture.pack());
  cw.put_scalar("bend.wall_s", wall_s);
}

void RunState::load(const io::CheckpointReader& r, std::size_t n_particles) {
  std::vector<double> v;
  r.get("bend.box", v);
  if (v.size() != 3) throw io::CheckpointError(r.name() + ": section 'bend.box' is malformed");
  box_m = {v[0], v[1], v[2]};
  E_voigt_Pa = r.scalar_f64("bend.E_voigt");
  energy0_J = r.scalar_f64("bend.energy0");
  support_length_m = r.scalar_f64("bend.support_length");
  dt_s = r.scalar_f64("bend.dt");
  r.get("bend.ux0", ux0);
  r.get("bend.uz0", uz0);
  progress.phase = r.scalar_i64("bend.phase");
  progress.approach_steps = r.scalar_i64("bend.approach_steps");
  progress.load_steps = r.scalar_i64("bend.load_steps");
  r.get("bend.z0", progress.z0);
  r.get("bend.fit_dz", fit.dz_m);
  r.get("bend.fit_f", fit.f_N);
  fit.ke_max = r.scalar_f64("bend.ke_max");
  next_snap = static_cast<std::size_t>(r.scalar_i64("bend.next_snap"));
  r.get("bend.pvd_times", pvd_times);
  pvd_tags.clear();
  for (std::string tx = r.text("bend.pvd_tags"); !tx.empty();) {
    const auto nl = tx.find('\n');
    pvd_tags.push_back(tx.substr(0, nl));
    tx = nl == std::string::npos ? "" : tx.substr(nl + 1);
  }
  if (pvd_tags.size() != pvd_times.size() || ux0.size() != n_particles ||
      uz0.size() != n_particles || fit.dz_m.size() != fit.f_N.size())
    throw io::CheckpointError(r.name() + ": the bending sections disagree in size");
  csv_bytes = r.scalar_i64("bend.csv_bytes");
  net_bytes = r.scalar_i64("bend.net_bytes");
  breaks_bytes = r.has("bend.breaks_bytes") ? r.scalar_i64("bend.breaks_bytes") : -1;
  wall_s = r.scalar_f64("bend.wall_s");
  if (r.has("bend.fracture")) {
    std::vector<double> fv;
    r.get("bend.fracture", fv);
    fracture.unpack(fv);
  }
}

Summary summarize(const SummaryInput& in) {
  const Spec& spec = *in.spec;
  const RunState& run = *in.run;
  const FractureObserver& frac = run.fracture;
  const double w = run.box_m[1], h = run.box_m[2], L = spec.span_m, a = spec.a_m;
  Summary out;
  out.fit = fit_line(run.fit.dz_m, run.fit.f_N);
  const LineFit& fit = out.fit;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Over the fit window; without fit points nothing was judged.
  const bool quasi_static = fit.n >= 3 && run.fit.ke_max < 0.01;
  const double E = fit.n < 3 ? nan : modulus_from_slope(spec, fit.slope, w, h);
  const double E_err = fit.n < 3 ? nan : modulus_from_slope(spec, fit.slope_std_err, w, h);
  const auto& win = run.fit.window;
  io::JsonObject j;
  j.real_or_null("E_Pa", E, 10).real_or_null("E_std_err_Pa", E_err, 6);
  j.real("E_voigt_Pa", run.E_voigt_Pa, 10);
  j.reals("fit_window_m", {win[0] * spec.dz_max_m, win[1] * spec.dz_max_m}, 10);
  j.real("fit_r2", fit.r2, 8).real("slope_N_per_m", fit.slope, 10);
  j.real("kinetic_to_elastic_max", run.fit.ke_max, 6).boolean("quasi_static", quasi_static);
  j.real("a_m", a, 10).real("span_m", L, 10);
  j.text("test", spec.three_point() ? "3-point" : "4-point");
  j.real("v_load_m_per_s", spec.v_load_m_s, 10);
  j.real("kn_N_per_m3", in.kn, 10).real("kt_N_per_m3", in.kt, 10).real("rb_m", in.rb, 10);
  j.real("w_m", w, 10).real("h_m", h, 10).real("density_scale", in.density_scale, 6);
  j.real("dt_s", run.dt_s, 10).integer("steps", in.steps);
  j.text("flexdem_version", in.version).text("git_commit", in.commit);
  j.fixed("wall_time_s", in.wall_s, 3);
  j.append(in.extra);
  // Flexural strength from the peak force (spec §8) and the outer-fibre strain at the peak, with
  // the formulas of the recorded curve.
  out.sigma_f_Pa = flexural_stress(spec, frac.f_max, w, h);
  out.eps_peak = flexural_strain(spec, frac.dz_at_f_max, h);
  if (run.failure) {
    const StrengthSpec& strength = *in.strength;
    // Strengths read from the specimen file have no single value.
    const bool from_file = strength.distribution == StrengthSpec::Distribution::file;
    auto num = [&](double v) { return from_file ? std::string("null") : io::json_number(v, 10); };
    const bool broke = frac.first_break_dz >= 0;
    j.text("strength_distribution", to_string(strength.distribution));
    j.put("sigma_c_Pa", num(strength.sigma_c_Pa)).put("tau_c_Pa", num(strength.tau_c_Pa));
    j.real("F_max_N", frac.f_max, 10).real("dz_at_F_max_m", frac.dz_at_f_max, 10);
    j.real("flexural_strength_Pa", out.sigma_f_Pa, 10).real("strain_at_peak", out.eps_peak, 10);
    j.integer("n_broken_bonds", in.n_broken);
    if (broke) {
      j.real("first_break_m", frac.first_break_dz, 10);
      j.reals("first_break_position_m", {frac.first_x, frac.first_y, frac.first_z}, 10);
    } else {
      j.put("first_break_m", "null").put("first_break_position_m", "null");
    }
    j.real("work_of_fracture_J_per_m2", frac.work / (w * h), 10);
    j.real("fracture_energy_J", in.fracture_energy_J, 10);
    j.real("kinetic_to_elastic_max_to_end", frac.ke_max_to_end, 6);
    j.text("stopped_by", frac.stopped_by_drop > 0 ? "force_drop" : "dz_max");
  }
  out.json = j.str();
  Result& res = out.result;
  res.E_Pa = E, res.E_std_err_Pa = E_err, res.E_voigt_Pa = run.E_voigt_Pa, res.fit_r2 = fit.r2;
  res.slope_N_per_m = fit.slope, res.kinetic_to_elastic_max = run.fit.ke_max;
  res.quasi_static = quasi_static;
  res.a_m = a, res.span_m = L, res.v_load_m_per_s = spec.v_load_m_s;
  res.kn_N_per_m3 = in.kn, res.kt_N_per_m3 = in.kt, res.rb_m = in.rb, res.dt_s = run.dt_s;
  res.density_scale = in.density_scale, res.wall_time_s = in.wall_s, res.steps = in.steps;
  res.three_point = spec.three_point();
  if (run.failure) {
    res.fracture = true;
    res.F_max_N = frac.f_max;
    res.flexural_strength_Pa = out.sigma_f_Pa;
    res.strain_at_peak = out.eps_peak;
    res.work_of_fracture_J_per_m2 = frac.work / (w * h);
    res.n_broken_bonds = in.n_broken;
  }
  return out;
}

Result read_result(const std::string& path) {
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
  Result r;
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

BendRun::BendRun(const RunSpec& spec, std::string dir,
                 std::chrono::steady_clock::time_point started)
    : spec_(spec), dir_(std::move(dir)), started_(started), solver_(make_solver(spec_)) {
  virtual_test::configure_model(spec_.specimen, m_);
}

BendRun::~BendRun() = default;

void BendRun::resume(const io::CheckpointReader& r) {
  // Everything that depends on the specimen as it was at the start comes from the checkpoint.
  io::load_state(r, s_);
  run_.load(r, s_.particles.size());
  m_.dt_s = run_.dt_s;
  add_support_shapes(spec_.test, m_, run_.support_length_m);
  if (m_.bodies.size() != s_.bodies.size())
    throw io::CheckpointError(r.name() + ": the checkpoint's supports do not match test.a");
  if (r.has("static.increment")) {
    if (!spec_.is_static)
      throw io::CheckpointError(r.name() + ": a static run's checkpoint (test.solver = \"static\")");
    static_resume_ = quasi_static::load_breaking_progress(r);
  } else if (spec_.is_static) {
    throw io::CheckpointError(r.name() + ": not a static run's checkpoint");
  }
  resumed_ = true;
}

void BendRun::load(const std::string& generated) {
  const double L = spec_.test.span_m;
  run_.box_m = virtual_test::load_specimen(spec_.specimen, m_, s_, generated).box_m;
  const auto [xmin, xmax] = virtual_test::x_extent(s_);
  if (-0.5 * L < xmin || 0.5 * L > xmax)
    throw InputError(fmt::format("{}: key 'test.span' = {:g} m is longer than the beam (particle "
                                 "centres span x = {:g} .. {:g} m)",
                                 spec_.specimen.source_name, L, xmin, xmax));
  virtual_test::scale_density(s_, spec_.density_scale);
  // Affine upper bound from the specimen's own bond list, before the supports touch it.
  const auto& box = run_.box_m;
  run_.E_voigt_Pa = voigt_bound(m_, s_, box[0] * box[1] * box[2]).E_x_Pa;
  run_.support_length_m = add_supports(spec_.test, m_, s_);
  run_.ux0.resize(s_.particles.size()), run_.uz0.resize(s_.particles.size());
  for (std::size_t k = 0; k < s_.particles.size(); ++k)
    run_.ux0[k] = s_.particles.x[k], run_.uz0[k] = s_.particles.z[k];
}

std::optional<TimeStepEstimate> BendRun::start() {
  run_.fit.window = spec_.fit_window;
  m_.finalize_pairs(spec_.specimen.restitution, spec_.specimen.friction);
  m_.viscous_damping_per_s = spec_.viscous_damping_per_s;
  m_.local_damping = spec_.local_damping;
  double rmin = 1e300;
  for (double r : s_.particles.radius) rmin = std::min(rmin, r);
  m_.neighbor_skin_m = 0.1 * rmin;
  return solver_->start(m_, s_, run_.dt_s, run_.energy0_J, resumed_);
}

void BendRun::open_outputs(const io::CheckpointReader* resume) {
  std::vector<std::string> cols = {"time_s", "dz_m"};
  for (const auto& b : m_.bodies) cols.push_back(b.name + "_fz_N");
  for (const char* q : {"F_upper_N", "flexural_stress_Pa", "flexural_strain", "kinetic_J",
                        "elastic_J"})
    cols.push_back(q);
  // With failure: the bonds broken so far, and the energy they took with them.
  run_.failure = solver_->checks_failure() || s_.bonds.broken() > 0;
  if (run_.failure) cols.push_back("broken_bonds"), cols.push_back("fracture_J");
  // A static run to fracture: where on the traced path each point is (docs/static-fracture.md).
  const bool events = run_.failure && spec_.is_static;
  if (events)
    for (const char* q : {"break_events", "point", "snap_back", "support_work_J", "released_J",
                          "F_control_N"})
      cols.push_back(q);
  out_ = std::make_unique<BendOutputs>(dir_, cols, run_.failure, run_, resume, events);
}

bool BendRun::snapshot_due(double dz) const {
  const std::vector<double>& snaps = spec_.snapshots;
  return run_.next_snap < snaps.size() &&
         dz >= snaps[run_.next_snap] * spec_.test.dz_max_m * (1 - 1e-9);
}

void BendRun::on_record(const Record& r) {
  const double w = run_.box_m[1], h = run_.box_m[2];
  // Flexural stress and strain as materials testers report them (tests_virtual/bending.hpp).
  const double sigma = flexural_stress(spec_.test, r.f_upper_N, w, h);
  const double eps = flexural_strain(spec_.test, r.dz_m, h);
  std::vector<double> row = {r.time_s, r.dz_m};
  for (double f : r.support_fz_N) row.push_back(f);
  for (double q : {r.f_upper_N, sigma, eps, r.kinetic_J, r.elastic_J}) row.push_back(q);
  if (run_.failure) {
    row.push_back(static_cast<double>(solver_->broken_bonds(s_)));
    row.push_back(s_.energy.fracture);
    if (r.point) {
      const quasi_static::StaticPoint& pt = *r.point;
      row.push_back(pt.events);
      row.push_back(static_cast<double>(pt.kind));
      row.push_back(pt.branch == quasi_static::StaticPoint::snap_back ? 1.0 : 0.0);
      row.push_back(s_.energy.body_work);
      row.push_back(s_.energy.fracture + s_.energy.dissipated);
      row.push_back(run_.fracture.control_force_N(r.f_upper_N, r.dz_m));
    }
  }
  out_->row(row);
  // Force network and VTK snapshots at the requested displacements (spec §5).
  if (snapshot_due(r.dz_m)) {
    out_->snapshot(m_, s_, r.dz_m);
    while (snapshot_due(r.dz_m)) ++run_.next_snap;
  }
  if (run_.failure) run_.fracture.on_record(r);
  run_.fit.add(r, spec_.test.dz_max_m, run_.failure && run_.fracture.n_broken > 0);
  if (each_) each_(r);
}

void BendRun::write_checkpoint(const quasi_static::BreakingProgress* static_progress) {
  io::CheckpointWriter cw;
  cw.put_text("run.kind", "bend");
  cw.put_text("run.flexdem_version", version());
  io::save_state(cw, s_);
  out_->sync();
  run_.wall_s = wall_before_ + std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                             started_).count();
  run_.save(cw);
  if (static_progress) save(cw, *static_progress);
  cw.write_atomic(dir_ + "/checkpoint.bin");
}

SolverEnd BendRun::run(const std::function<SafePoint(std::int64_t step)>& safe_point,
                       const std::function<void(const Record&)>& each) {
  each_ = each;
  t_load_ = std::chrono::steady_clock::now();
  step_at_start_ = s_.step;
  wall_before_ = run_.wall_s;
  // Stops an unstable integration (analysis/energy_guard.hpp); the supports do the work.
  const EnergyGuard guard{run_.energy0_J, m_.dt_s, "supports",
                          ", or overlapping input. The last checkpoint, if any, is kept"};
  SolverHooks hooks;
  hooks.record = [&](const Record& r) {
    guard.check(r.step, r.kinetic_J, s_.energy.body_work);
    on_record(r);
  };
  hooks.after_step = [&](const Progress& pr, const std::vector<BondBreak>& breaks) {
    if (run_.failure && !breaks.empty()) {
      out_->breaks(breaks);
      run_.fracture.on_breaks(breaks, upper_dz_m(pr, s_));
    }
    if (pr.phase == Progress::done) return true;
    // Checkpoints: every N steps and/or every so much wall time; a stop (at a step, after a
    // wall time, on SIGINT / SIGTERM) writes one first.
    const SafePoint act = safe_point(s_.step);
    if (act != SafePoint::go_on) write_checkpoint();
    return act != SafePoint::checkpoint_and_stop;
  };
  hooks.finished = [&] {
    if (!run_.failure) return false;
    // A static run ends at the first equilibrium whose control force is below the stop level:
    // its force does not ring.
    if (spec_.is_static)
      return run_.fracture.after_equilibrium(upper_force_N(s_), upper_dz_m(run_.progress, s_),
                                             spec_.stop_drop);
    return run_.fracture.after_loading_step(upper_force_N(s_), upper_dz_m(run_.progress, s_),
                                            spec_.stop_drop, spec_.stop_hold);
  };
  hooks.static_breaks = [&](const std::vector<quasi_static::StaticBreak>& b) {
    if (b.empty()) return;
    std::vector<BondBreak> bonds;
    for (const quasi_static::StaticBreak& x : b) bonds.push_back(x.bond);
    const quasi_static::BreakPlace& at = b.front().at;
    out_->breaks(bonds, io::BreakEvent{at.event, at.level, at.force_N});
    run_.fracture.on_breaks(bonds, at.level);
  };
  hooks.static_confirm_end = [&](double f_at_reach) {
    return run_.fracture.confirm_end(f_at_reach, spec_.stop_drop);
  };
  hooks.wants_state = [&](double dz) { return snapshot_due(dz); };
  hooks.static_safe_point = [&](std::int64_t equilibria) {
    static_equilibria_ = equilibria;
    const SafePoint act = safe_point(equilibria);
    return act == SafePoint::go_on ? 0 : act == SafePoint::checkpoint ? 1 : 2;
  };
  hooks.write_static_checkpoint = [&](const quasi_static::BreakingProgress& p) { write_checkpoint(&p); };
  hooks.static_resume = static_resume_ ? &*static_resume_ : nullptr;
  const SolverEnd end = solver_->run(m_, s_, run_.progress, hooks);
  // A beam broken through before dz_max gets a last snapshot (force network and VTK) of its
  // broken state, where the remaining test.snapshots would have come.
  if (end.kind == SolverEnd::done && run_.fracture.stopped_by_drop > 0 &&
      run_.next_snap < spec_.snapshots.size()) {
    out_->snapshot(m_, s_, upper_dz_m(run_.progress, s_));
    run_.next_snap = spec_.snapshots.size();
  }
  out_->close();
  t_end_ = std::chrono::steady_clock::now();
  return end;
}

std::int64_t BendRun::checkpoint_step() const {
  if (!spec_.is_static) return s_.step;
  return static_equilibria_ > 0 ? static_equilibria_ : static_resume_ ? static_resume_->stats.equilibria : 0;
}

double BendRun::wall_s() const {
  return wall_before_ + std::chrono::duration<double>(t_end_ - started_).count();
}

RunFacts BendRun::facts(bool huge_pages) const {
  RunFacts f;
  f.loop_wall_s = std::chrono::duration<double>(t_end_ - t_load_).count();
  f.loop_steps = std::max<std::int64_t>(1, s_.step - step_at_start_);
  f.huge_pages = huge_pages;
  return f;
}

Summary BendRun::summarize(double wall_s, bool huge_pages, const std::string& version,
                           const std::string& commit) const {
  const virtual_test::SpecimenSpec& sp = spec_.specimen;
  // The bonds broken by the end (a specimen file may bring broken ones too).
  const SummaryInput in{&spec_.test, &run_, &sp.strength, sp.kn_N_m3, sp.kt_N_m3, sp.rb_m,
                        spec_.density_scale, s_.step,
                        static_cast<std::int64_t>(s_.bonds.broken()), s_.energy.fracture, wall_s,
                        version, commit, solver_->result_keys(s_, facts(huge_pages))};
  return bending::summarize(in);
}

std::int64_t BendRun::steps() const { return solver_->steps(m_); }
std::string BendRun::describe() const { return solver_->describe(m_, s_); }
std::string BendRun::report() const { return solver_->report(s_, facts(false)); }
const char* BendRun::step_name() const { return solver_->step_name(); }

}  // namespace flexdem::bending
