#include "tests_virtual/compress_run.hpp"

#include <algorithm>
#include <stdexcept>

#include <fmt/format.h>

#include "analysis/energy.hpp"
#include "analysis/energy_guard.hpp"
#include "analysis/voigt.hpp"
#include "core/errors.hpp"
#include "core/parallel.hpp"
#include "io/checkpoint_state.hpp"
#include "io/csv_series.hpp"
#include "io/json_writer.hpp"

namespace flexdem::compression {

void FitObserver::add(const Record& r, double strain_max) {
  stress_end_Pa = r.stress_Pa;
  if (r.strain_nominal >= window[0] * strain_max * (1 - 1e-9) &&
      r.strain_nominal <= window[1] * strain_max * (1 + 1e-9)) {
    eps.push_back(r.strain_gauge), sigma.push_back(r.stress_Pa);
    if (r.elastic_J > 0) ke_max = std::max(ke_max, r.kinetic_J / r.elastic_J);
  }
}

CompressRun::CompressRun(const RunSpec& spec) : spec_(spec) {
  virtual_test::configure_model(spec_.specimen, m_);
  specimen_ = virtual_test::load_specimen(spec_.specimen, m_, s_);
  const auto& box = specimen_.box_m;
  virtual_test::scale_density(s_, spec_.density_scale);
  E_voigt_Pa_ = voigt_bound(m_, s_, box[0] * box[1] * box[2]).E_x_Pa;
  try {
    lay_ = setup(spec_.test, s_, box[1], box[2]);
  } catch (const std::invalid_argument& e) {
    throw InputError(fmt::format("{}: {}", spec_.specimen.source_name, e.what()));
  }
  m_.viscous_damping_per_s = spec_.viscous_damping_per_s;
  m_.local_damping = spec_.local_damping;
  double rmin = 1e300;
  for (double r : s_.particles.radius) rmin = std::min(rmin, r);
  m_.neighbor_skin_m = 0.1 * rmin;
  if (spec_.is_static) {
    m_.dt_s = 0;  // no time steps
  } else {
    engine_.emplace(m_, s_);
    estimate_ = virtual_test::set_time_step(spec_.stepping, m_, s_);
  }
  // Energy the beam holds before the test, which the energy guard allows for.
  update_energy(m_, s_);
  energy0_J_ = s_.energy.total();
  fit_.window = spec_.fit_window;
}

void CompressRun::run(const std::string& dir, const std::function<void(const Record&)>& each) {
  io::CsvSeries csv(dir + "/stress_strain.csv",
                    {"time_s", "strain_nominal", "strain_gauge", "stress_Pa", "F_left_N",
                     "F_right_N", "kinetic_J", "elastic_J"});
  auto record = [&](const Record& r) {
    csv.row({r.time_s, r.strain_nominal, r.strain_gauge, r.stress_Pa, r.f_left_N, r.f_right_N,
             r.kinetic_J, r.elastic_J});
    fit_.add(r, spec_.test.strain_max);
    if (each) each(r);
  };
  if (spec_.is_static) {
    static_stats_ = run_static(spec_.test, lay_, spec_.static_solve, m_, s_, record);
  } else {
    // Stops an unstable integration; the grips do the work.
    const EnergyGuard guard{energy0_J_, m_.dt_s, "grips", ""};
    Progress pr;
    compression::run(spec_.test, lay_, m_, s_, *engine_, spec_.stepping.record_every,
                     [&](const Record& r) {
                       guard.check(r.step, r.kinetic_J, s_.energy.body_work);
                       record(r);
                     },
                     pr);
  }
  csv.close();
}

Summary CompressRun::summarize(double wall_s, const std::string& version,
                               const std::string& commit) const {
  Summary out;
  out.fit = fit_line(fit_.eps, fit_.sigma);
  const LineFit& fit = out.fit;
  const Spec& t = spec_.test;
  const auto& box = specimen_.box_m;
  const bool quasi_static = spec_.is_static || fit_.ke_max < 0.01;
  io::JsonObject j;
  j.real_or_null("E_Pa", fit.slope, 10).real_or_null("E_std_err_Pa", fit.slope_std_err, 6);
  j.real("E_voigt_Pa", E_voigt_Pa_, 10).reals("fit_window", {fit_.window[0], fit_.window[1]}, 10);
  j.real("fit_r2", fit.r2, 8).real("kinetic_to_elastic_max", fit_.ke_max, 6);
  j.boolean("quasi_static", quasi_static).text("test", t.tension ? "tension" : "compression");
  j.real("strain_max", t.strain_max, 10).real("stress_end_Pa", fit_.stress_end_Pa, 10);
  j.real("v_load_m_per_s", t.v_load_m_s, 10).real("grip_length_m", lay_.grip_length_m, 10);
  j.real("gauge_length_m", lay_.gauge_x0_right - lay_.gauge_x0_left, 10);
  j.put("grip_particles", fmt::format("[{}, {}]", lay_.left.size(), lay_.right.size()));
  j.real("w_m", box[1], 10).real("h_m", box[2], 10);
  j.real("kn_N_per_m3", specimen_.kn_N_m3, 10).real("kt_N_per_m3", specimen_.kt_N_m3, 10);
  j.real("rb_m", specimen_.rb_m, 10);
  j.real("density_scale", spec_.density_scale, 6).real("dt_s", m_.dt_s, 10);
  j.integer("steps", s_.step).text("state_hash", fmt::format("{:016x}", io::state_bits_hash(s_)));
  j.integer("threads", parallel::threads());
  j.text("flexdem_version", version).text("git_commit", commit).fixed("wall_time_s", wall_s, 3);
  j.text("solver", spec_.is_static ? "static" : "explicit");
  if (spec_.is_static) {
    const quasi_static::StaticStats& st = static_stats_;
    j.integer("increments", st.increments - 1).integer("newton_iterations", st.newton_iterations);
    j.text("linear_solver", st.linear_solver).integer("linear_iterations", st.linear_iterations);
    j.integer("factorizations", st.factorizations).real_or_null("residual_rel", st.residual_rel, 4);
    j.fixed("solve_wall_time_s", st.solve_wall_time_s, 3);
  }
  out.json = j.str();
  Result& res = out.result;
  res.E_Pa = fit.slope, res.E_std_err_Pa = fit.slope_std_err, res.E_voigt_Pa = E_voigt_Pa_;
  res.fit_r2 = fit.r2, res.kinetic_to_elastic_max = fit_.ke_max, res.quasi_static = quasi_static;
  res.stress_end_Pa = fit_.stress_end_Pa, res.dt_s = m_.dt_s, res.steps = s_.step;
  return out;
}

}  // namespace flexdem::compression
