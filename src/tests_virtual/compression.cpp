#include "tests_virtual/compression.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

#include "analysis/energy.hpp"
#include "core/portable_math.hpp"

namespace flexdem::compression {

namespace {
double mean_x(const Particles& p, const std::vector<std::uint32_t>& idx) {
  double sum = 0;
  for (std::uint32_t a : idx) sum += p.x[a];  // fixed order: the same bits on any thread count
  return sum / static_cast<double>(idx.size());
}
double sum_fx(const Particles& p, const std::vector<std::uint32_t>& idx) {
  double sum = 0;
  for (std::uint32_t a : idx) sum += p.fx[a];
  return sum;
}
/// Each grip's displacement at the end [m]: half the imposed shortening.
double grip_travel_m(const Spec& spec, const Layout& lay) {
  return 0.5 * spec.strain_max * lay.grip_length_m;
}
}  // namespace

Layout setup(const Spec& spec, State& s, double w_m, double h_m) {
  Particles& p = s.particles;
  const std::size_t n = p.size();
  if (n == 0) throw std::invalid_argument("compression: the beam has no particles");
  if (!(spec.strain_max > 0 && spec.strain_max < 0.5))
    throw std::invalid_argument(
        fmt::format("compression: strain_max = {:g} must lie in (0, 0.5)", spec.strain_max));
  if (!(spec.v_load_m_s > 0))
    throw std::invalid_argument(
        fmt::format("compression: v_load = {:g} m/s must be positive", spec.v_load_m_s));
  if (!(spec.ramp >= 0 && spec.ramp < 1))
    throw std::invalid_argument(
        fmt::format("compression: ramp = {:g} must lie in [0, 1)", spec.ramp));
  if (!(spec.gauge > 0 && spec.gauge < 1))
    throw std::invalid_argument(
        fmt::format("compression: gauge = {:g} must lie in (0, 1)", spec.gauge));
  double xmin = p.x[0], xmax = p.x[0], dsum = 0;
  for (std::size_t a = 0; a < n; ++a) {
    xmin = std::min(xmin, p.x[a]), xmax = std::max(xmax, p.x[a]);
    dsum += 2 * p.radius[a];
  }
  const double d = dsum / static_cast<double>(n);  // mean diameter
  const double grip = spec.grip_m > 0 ? spec.grip_m : 2 * d;
  Layout lay;
  double inner_left = xmin, inner_right = xmax;
  for (std::size_t a = 0; a < n; ++a) {
    const auto k = static_cast<std::uint32_t>(a);
    if (p.x[a] < xmin + grip) lay.left.push_back(k), inner_left = std::max(inner_left, p.x[a]);
    else if (p.x[a] > xmax - grip)
      lay.right.push_back(k), inner_right = std::min(inner_right, p.x[a]);
  }
  lay.grip_length_m = inner_right - inner_left;
  // Gauge marks at +-gauge/2 of the centre-to-centre length about the middle; each slab holds the
  // free particles within one mean diameter of its mark.
  const double xc = 0.5 * (xmin + xmax), half = 0.5 * spec.gauge * (xmax - xmin);
  const double mark_l = xc - half, mark_r = xc + half;
  // Each mark a grip thickness (and a particle diameter) or more inside the grips, where the
  // state is uniaxial.
  const double clear = std::max(grip, d);
  if (!(mark_l - clear >= inner_left && mark_r + clear <= inner_right))
    throw std::invalid_argument(fmt::format(
        "compression: the gauge marks at x = {:g} and {:g} m (gauge = {:g} of the beam) reach "
        "into the grips, whose inner particles lie at x = {:g} and {:g} m: each mark must lie "
        "a grip thickness ({:g} m) inside them; use a shorter gauge, thinner grips or a longer "
        "beam",
        mark_l, mark_r, spec.gauge, inner_left, inner_right, grip));
  for (std::size_t a = 0; a < n; ++a) {
    const auto k = static_cast<std::uint32_t>(a);
    if (p.motion[a] != Motion::free) continue;
    if (std::fabs(p.x[a] - mark_l) < d) lay.gauge_left.push_back(k);
    if (std::fabs(p.x[a] - mark_r) < d) lay.gauge_right.push_back(k);
  }
  if (lay.left.empty() || lay.right.empty() || lay.gauge_left.empty() || lay.gauge_right.empty())
    throw std::invalid_argument("compression: a grip or gauge slab holds no particle");
  lay.gauge_x0_left = mean_x(p, lay.gauge_left);
  lay.gauge_x0_right = mean_x(p, lay.gauge_right);
  lay.area_m2 = w_m * h_m;
  for (const auto* grip_idx : {&lay.left, &lay.right})
    for (std::uint32_t a : *grip_idx) {
      p.motion[a] = Motion::prescribed;
      p.set_vel(a, {0, 0, 0});
      p.set_omega(a, {0, 0, 0});
    }
  return lay;
}

std::int64_t loading_steps(const Spec& spec, const Layout& lay, double dt_s) {
  const double u = grip_travel_m(spec, lay);
  const double tau = 2.0 * spec.ramp * u / spec.v_load_m_s;
  const auto ramp_steps = static_cast<std::int64_t>(std::ceil(tau / dt_s - 1e-9));
  return ramp_steps +
         static_cast<std::int64_t>(std::ceil((1.0 - spec.ramp) * u / (spec.v_load_m_s * dt_s) - 1e-9));
}

Record measure(const Spec& spec, const Layout& lay, const Model& m, State& s) {
  update_energy(m, s);
  const Particles& p = s.particles;
  const double sign = spec.tension ? -1.0 : 1.0;  // compression positive; tension positive
  Record r;
  r.step = s.step;
  r.time_s = s.time_s;
  r.f_left_N = sum_fx(p, lay.left), r.f_right_N = sum_fx(p, lay.right);
  r.stress_Pa = sign * 0.5 * (r.f_right_N - r.f_left_N) / lay.area_m2;
  const double gl = mean_x(p, lay.gauge_left) - lay.gauge_x0_left;
  const double gr = mean_x(p, lay.gauge_right) - lay.gauge_x0_right;
  r.strain_gauge = -sign * (gr - gl) / (lay.gauge_x0_right - lay.gauge_x0_left);
  r.strain_nominal = 0;  // set by run from the grips' travel
  // The kinetic energy of the free particles only: the grips move at the speed they are given,
  // and their motion is the loading, not a dynamic error of the test.
  double kin = 0;
  for (std::size_t a = 0; a < p.size(); ++a)
    if (p.motion[a] == Motion::free)
      kin += 0.5 / p.inv_mass[a] * (p.vx[a] * p.vx[a] + p.vy[a] * p.vy[a] + p.vz[a] * p.vz[a]) +
             0.5 / p.inv_inertia[a] * (p.wx[a] * p.wx[a] + p.wy[a] * p.wy[a] + p.wz[a] * p.wz[a]);
  r.kinetic_J = kin;
  r.elastic_J = s.energy.bond_elastic + s.energy.contact_elastic;
  return r;
}

void run(const Spec& spec, const Layout& lay, const Model& m, State& s, Engine& e,
         std::int64_t record_every, const std::function<void(const Record&)>& record,
         Progress& pr, const std::function<bool(const Progress&)>& after_step) {
  if (record_every < 1) throw std::invalid_argument("compression: record_every must be >= 1");
  Particles& p = s.particles;
  const double u_max = grip_travel_m(spec, lay);
  // With a ramp the speed rises as v(t) = v_load (1 - cos(pi t / tau)) / 2 over
  // tau = 2 ramp u_max / v_load, which covers ramp * u_max (as in the bending test).
  const double tau = 2.0 * spec.ramp * u_max / spec.v_load_m_s;
  const auto ramp_steps = static_cast<std::int64_t>(std::ceil(tau / m.dt_s - 1e-9));
  const std::int64_t steps = loading_steps(spec, lay, m.dt_s);
  const double inward = spec.tension ? -1.0 : 1.0;  // the left grip moves +x in compression
  // The grips' travel so far, summed step by step exactly as the particles drift.
  double travel = 0;
  auto speed = [&](std::int64_t k) {
    double v = spec.v_load_m_s;
    if (k <= ramp_steps && tau > 0) {
      const double t = std::min((static_cast<double>(k) - 0.5) * m.dt_s, tau);
      v *= 0.5 * (1.0 - pmath::cos(std::numbers::pi * t / tau));
    }
    return v;
  };
  for (std::int64_t k = 1; k <= pr.load_steps; ++k) travel += speed(k) * m.dt_s;
  auto make_record = [&] {
    Record r = measure(spec, lay, m, s);
    r.strain_nominal = 2 * travel / lay.grip_length_m;
    return r;
  };
  if (pr.done) return;
  if (pr.load_steps == 0) record(make_record());
  for (std::int64_t k = pr.load_steps + 1; k <= steps; ++k) {
    const double v = speed(k);
    for (std::uint32_t a : lay.left) p.vx[a] = inward * v;
    for (std::uint32_t a : lay.right) p.vx[a] = -inward * v;
    e.step();
    travel += v * m.dt_s;
    pr.load_steps = k;
    const bool last = k == steps;
    if (k % record_every == 0 || last) record(make_record());
    if (last) pr.done = true;
    if (after_step && !after_step(pr)) return;
  }
  pr.done = true;
}

}  // namespace flexdem::compression
