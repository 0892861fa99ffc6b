#include "tests_virtual/bending.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "analysis/energy.hpp"
#include "core/portable_math.hpp"
#include "core/reduce.hpp"

namespace flexdem::bending {

namespace {
constexpr std::size_t kFirstUpper = 2;  // add_supports: lower left, lower right, then the upper
}  // namespace

namespace {

/// z of a support's axis at which it first touches the particles from above (+1) or below (-1).
double touch_height(const Particles& p, double xs, double R, double side) {
  double best = side > 0 ? -std::numeric_limits<double>::infinity()
                         : std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < p.size(); ++k) {
    const double dx = p.x[k] - xs, reach = R + p.radius[k];
    if (std::fabs(dx) >= reach) continue;
    const double z = p.z[k] + side * std::sqrt(reach * reach - dx * dx);
    best = side > 0 ? std::max(best, z) : std::min(best, z);
  }
  return best;
}

}  // namespace

namespace {

void add_shape(Model& m, const char* name, double r_load, double len) {
  BodyShape b;
  b.name = name;
  b.kind = BodyKind::cylinder;
  b.radius_m = r_load;
  b.length_m = len;
  m.bodies.push_back(b);
}

// x position and side (+1 above the beam, -1 below) of each support, in body order.
std::vector<std::pair<double, double>> support_layout(const Spec& spec) {
  std::vector<std::pair<double, double>> v = {{-0.5 * spec.span_m, -1.0}, {0.5 * spec.span_m, -1.0}};
  if (spec.three_point()) {
    v.push_back({0.0, +1.0});
  } else {
    v.push_back({-(0.5 * spec.span_m - spec.a_m), +1.0});
    v.push_back({0.5 * spec.span_m - spec.a_m, +1.0});
  }
  return v;
}

const char* support_name(const Spec& spec, std::size_t k) {
  static const char* three[] = {"lower_left", "lower_right", "upper"};
  static const char* four[] = {"lower_left", "lower_right", "upper_left", "upper_right"};
  return spec.three_point() ? three[k] : four[k];
}

}  // namespace

void add_support_shapes(const Spec& spec, Model& m, double len) {
  const auto layout = support_layout(spec);
  for (std::size_t k = 0; k < layout.size(); ++k) add_shape(m, support_name(spec, k), spec.r_load_m, len);
}

double add_supports(const Spec& spec, Model& m, State& s) {
  const Particles& p = s.particles;
  double ymin = 1e300, ymax = -1e300;
  for (std::size_t k = 0; k < p.size(); ++k)
    ymin = std::min(ymin, p.y[k] - p.radius[k]), ymax = std::max(ymax, p.y[k] + p.radius[k]);
  const double len = spec.support_length_m > 0 ? spec.support_length_m : 1.5 * (ymax - ymin);
  const double yc = 0.5 * (ymin + ymax);
  add_support_shapes(spec, m, len);
  for (const auto& [x, side] : support_layout(spec)) {
    BodyState bs;
    const double zt = touch_height(p, x, spec.r_load_m, side);
    bs.position = Vec3{x, yc, zt + side * spec.approach_gap_m};
    bs.velocity = Vec3{0, 0, -side * spec.v_approach_m_s};
    s.bodies.push_back(bs);
  }
  return len;
}

std::int64_t loading_steps(const Spec& spec, double dt_s) {
  const double tau = 2.0 * spec.ramp * spec.dz_max_m / spec.v_load_m_s;
  const auto ramp_steps = static_cast<std::int64_t>(std::ceil(tau / dt_s - 1e-9));
  return ramp_steps + static_cast<std::int64_t>(std::ceil(
                          (1.0 - spec.ramp) * spec.dz_max_m / (spec.v_load_m_s * dt_s) - 1e-9));
}

void run(const Spec& spec, Model& m, State& s, Engine& e, std::int64_t record_every,
         const std::function<void(const Record&)>& record, Progress& pr,
         const std::function<bool(const Progress&)>& after_step,
         const std::function<bool()>& finished) {
  const std::size_t nb = s.bodies.size(), first_upper = kFirstUpper;
  Particles& p = s.particles;
  auto remove_drift = [&] {
    if (!spec.remove_drift) return;
    // Rigid-body modes the frictionless cylinders leave free: translation in x and y, and the
    // rotation about z (yaw). Under a prescribed deflection yaw is even unstable: a yawed beam
    // spans the supports obliquely, is more compliant and stores less energy, so a tiny yaw
    // grows exponentially. The mass-weighted mean velocity in x and y and the rigid yaw rate
    // w = L_z / I_zz (about the centre of mass, particle spins included) are removed: a rigid
    // velocity field, which changes no distance between particles and exerts no force.
    const auto r = deterministic_sum<7>(p.size(), [&](std::size_t a, std::array<double, 7>& acc) {
      if (p.motion[a] != Motion::free) return;
      const double mass = 1.0 / p.inv_mass[a], inertia = 1.0 / p.inv_inertia[a];
      acc[0] += mass;
      acc[1] += mass * p.x[a], acc[2] += mass * p.y[a];
      acc[3] += mass * p.vx[a], acc[4] += mass * p.vy[a];
      acc[5] += mass * (p.x[a] * p.vy[a] - p.y[a] * p.vx[a]) + inertia * p.wz[a];
      acc[6] += mass * (p.x[a] * p.x[a] + p.y[a] * p.y[a]) + inertia;
    });
    const double M = r[0], X = r[1] / M, Y = r[2] / M, vx = r[3] / M, vy = r[4] / M;
    const double Lz = r[5] - M * (X * vy - Y * vx), Izz = r[6] - M * (X * X + Y * Y);
    const double w = Izz > 0 ? Lz / Izz : 0.0;
    for (std::size_t a = 0; a < p.size(); ++a)
      if (p.motion[a] == Motion::free) {
        p.vx[a] -= vx - w * (p.y[a] - Y);
        p.vy[a] -= vy + w * (p.x[a] - X);
        p.wz[a] -= w;
      }
  };
  // Approach: each support moves until it first carries force, then stops.
  const std::int64_t max_approach =
      static_cast<std::int64_t>(std::ceil(4.0 * spec.approach_gap_m /
                                          (spec.v_approach_m_s * m.dt_s))) + 1000;
  auto touching = [&](std::size_t k) { return std::fabs(s.bodies[k].force.z) > 0.0; };
  while (pr.phase == Progress::approach) {
    bool all = true;
    for (std::size_t k = 0; k < nb; ++k) {
      if (touching(k)) s.bodies[k].velocity = Vec3{};
      all = all && touching(k);
    }
    if (all) {
      // Loading starts: lower supports fixed, upper ones down at v_load (after the ramp).
      for (std::size_t k = 0; k < nb; ++k) s.bodies[k].velocity = Vec3{};
      pr.z0.resize(nb);
      for (std::size_t k = 0; k < nb; ++k) pr.z0[k] = s.bodies[k].position.z;
      pr.phase = Progress::loading;
      break;
    }
    if (pr.approach_steps >= max_approach)
      throw std::runtime_error("bending: the supports did not all touch the beam during the "
                               "approach (check the span against the beam length)");
    e.step();
    remove_drift();
    ++pr.approach_steps;
    if (after_step && !after_step(pr)) return;
  }
  // Loading. With a ramp the speed rises as v(t) = v_load (1 - cos(pi t / tau)) / 2 over
  // tau = 2 ramp dz_max / v_load, which covers ramp * dz_max; a smooth start excites far less
  // ringing of the beam than a step in speed.
  const double tau = 2.0 * spec.ramp * spec.dz_max_m / spec.v_load_m_s;
  const auto ramp_steps = static_cast<std::int64_t>(std::ceil(tau / m.dt_s - 1e-9));
  const std::int64_t steps = loading_steps(spec, m.dt_s);
  auto set_speed = [&](std::int64_t k) {
    // Speed over step k (1-based): the ramp's value at the step's midpoint.
    double v = spec.v_load_m_s;
    if (k <= ramp_steps && tau > 0) {
      const double t = std::min((static_cast<double>(k) - 0.5) * m.dt_s, tau);
      v *= 0.5 * (1.0 - pmath::cos(std::numbers::pi * t / tau));
    }
    for (std::size_t b = first_upper; b < nb; ++b) s.bodies[b].velocity = Vec3{0, 0, -v};
  };
  auto make_record = [&] {
    update_energy(m, s);
    Record r;
    r.step = s.step;
    r.time_s = s.time_s;
    r.dz_m = upper_dz_m(pr, s);
    r.f_upper_N = upper_force_N(s);
    for (std::size_t k = 0; k < nb; ++k) r.support_fz_N.push_back(s.bodies[k].force.z);
    r.kinetic_J = s.energy.kinetic_translational + s.energy.kinetic_rotational;
    r.elastic_J = s.energy.bond_elastic + s.energy.contact_elastic;
    return r;
  };
  if (pr.phase != Progress::loading) return;
  if (pr.load_steps == 0) record(make_record());
  for (std::int64_t k = pr.load_steps + 1; k <= steps; ++k) {
    set_speed(k);
    e.step();
    remove_drift();
    pr.load_steps = k;
    const bool last = k == steps || (finished && finished());
    if (k % record_every == 0 || last) record(make_record());
    if (last) pr.phase = Progress::done;
    if (after_step && !after_step(pr)) return;
    if (last) break;
  }
  pr.phase = Progress::done;
}

double upper_force_N(const State& s) {
  double f = 0;
  for (std::size_t k = kFirstUpper; k < s.bodies.size(); ++k) f += s.bodies[k].force.z;
  return f;
}

double upper_dz_m(const Progress& pr, const State& s) {
  return pr.z0.size() > kFirstUpper ? pr.z0[kFirstUpper] - s.bodies[kFirstUpper].position.z : 0.0;
}

double flexural_stress(const Spec& spec, double F, double w, double h) {
  return spec.three_point() ? 3 * F * spec.span_m / (2 * w * h * h) : 3 * F * spec.a_m / (w * h * h);
}

double flexural_strain(const Spec& spec, double dz, double h) {
  const double L = spec.span_m, a = spec.a_m;
  return spec.three_point() ? 6 * h * dz / (L * L) : 12 * h * dz / (a * (3 * L - 4 * a));
}

double modulus_from_slope(const Spec& spec, double k, double w, double h) {
  const double I = w * h * h * h / 12.0, L = spec.span_m, a = spec.a_m;
  if (spec.three_point()) return L * L * L * k / (48.0 * I);
  return L * a * a * k / (4.0 * I) * (1.0 - 4.0 * a / (3.0 * L));
}

}  // namespace flexdem::bending
