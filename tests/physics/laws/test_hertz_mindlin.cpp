// Hertz–Mindlin contact with Tsuji damping and a Coulomb limit (spec §2):
//  - the static normal force is 4/3 E* sqrt(R*) d^(3/2), along +n on j, and nothing acts (and
//    the tangential history is forgotten) once the spheres no longer overlap;
//  - a head-on collision rebounds with a normal velocity ratio within 2% of e (unclamped law);
//  - the tangential force never leaves the Coulomb cone, and while sliding the history is rescaled
//    so that the spring force alone sits on the cone;
//  - in steady sliding the energy booked as dissipated equals the work of the friction force;
//  - as the contact turns rigidly, the tangential history stays in the tangent plane with its
//    length kept.
#include <gtest/gtest.h>
#include "core/parallel.hpp"

#include <cmath>
#include <cstring>
#include <numbers>
#include <random>

#include "laws/hertz_mindlin.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

using laws::HertzMindlin;

constexpr double kRho = 3980.0;

// Radii that are exact binary fractions (about 10.5 µm and 17.2 µm), so r_i + r_j is exact and the
// overlap of the represented geometry is known exactly (Sterbenz); the 1e-12 check below then
// tests the law, not the rounding of its input.
const double kRi = std::ldexp(0x1.6p0, -17);  // 1.0490e-5 m
const double kRj = std::ldexp(0x1.2p0, -16);  // 1.7166e-5 m

double mass(double r) {
  return kRho * 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

HertzMindlin::Params params(const Model& m) {
  const PairParams& pp = m.pp(0, 0);
  return {pp.E_star_Pa, pp.G_star_Pa, pp.beta, pp.friction};
}

HertzMindlin::Geometry at_rest(const Vec3& d, double ri, double rj) {
  const double mi = mass(ri), mj = mass(rj);
  return {d.x, d.y, d.z, ri, rj, 0, 0, 0, 0, 0, 0, 0, 0, 0, mi * mj / (mi + mj)};
}

TEST(HertzMindlin, static_normal_force_is_four_thirds_Estar_sqrtRstar_d_to_the_three_halves) {
  const Model m = testing::alumina_model(1e-9, 0.9, 0.5);
  const HertzMindlin::Params prm = params(m);
  const double rsum = kRi + kRj;
  ASSERT_EQ(rsum - kRi, kRj);  // the sum is exact
  const double Rs = kRi * kRj / rsum;
  // Along each axis, both signs, so |x_j - x_i| is exact: sqrt(fl(x^2)) == |x| in IEEE doubles.
  const Vec3 axes[] = {{1, 0, 0}, {0, -1, 0}, {0, 0, 1}, {-1, 0, 0}};
  for (const Vec3& ax : axes) {
    for (double frac : {1e-6, 1e-5, 1e-4, 1e-3, 1e-2}) {
      const double dist = rsum - frac * Rs;
      const double d = rsum - dist;  // the represented overlap, exact (Sterbenz)
      HertzMindlin::History h{0, 0, 0};
      HertzMindlin::Load L;
      HertzMindlin::eval(at_rest(ax * dist, kRi, kRj), prm, h, 1e-9, L);
      const double expect = 4.0 / 3.0 * prm.E_star * std::sqrt(Rs) * d * std::sqrt(d);
      const Vec3 F{L.fx, L.fy, L.fz};
      // Force on j points along +n (from i to j) and has the Hertz magnitude.
      EXPECT_NEAR(dot(F, ax), expect, 1e-12 * expect) << "overlap/R* = " << frac;
      EXPECT_EQ(norm(F - ax * dot(F, ax)), 0.0) << "overlap/R* = " << frac;
      EXPECT_EQ(L.mix, 0.0);
      EXPECT_EQ(L.mjy, 0.0);
      EXPECT_EQ(L.dissipated, 0.0);
    }
  }
  // A general direction: the force is along +n (to rounding) and its magnitude is Hertzian to
  // the rounding of the overlap (|x| ~ 3e-5 m, so about 1e-20 m absolute on d).
  const Vec3 n = Vec3{1, -2, 2} / 3.0;
  for (double frac : {1e-4, 1e-3, 1e-2}) {
    const double d = frac * Rs;
    HertzMindlin::History h{0, 0, 0};
    HertzMindlin::Load L;
    HertzMindlin::eval(at_rest(n * (rsum - d), kRi, kRj), prm, h, 1e-9, L);
    const Vec3 F{L.fx, L.fy, L.fz};
    const double expect = 4.0 / 3.0 * prm.E_star * std::sqrt(Rs) * std::pow(d, 1.5);
    EXPECT_GT(dot(F, n), 0.0);
    EXPECT_NEAR(dot(F, n), expect, 1e-9 * expect);
    EXPECT_LT(norm(cross(F, n)), 1e-14 * norm(F));
  }
}

TEST(HertzMindlin, no_overlap_gives_no_load_and_forgets_the_tangential_history) {
  const Model m = testing::alumina_model(1e-9, 0.9, 0.5);
  const HertzMindlin::Params prm = params(m);
  const double rsum = kRi + kRj;
  for (double gap : {0.0, 1e-12, 1e-7}) {  // touching exactly (d = 0) and apart (d < 0)
    HertzMindlin::Geometry g = at_rest({0, 0, rsum + gap}, kRi, kRj);
    g.dvx = 0.3, g.wiy = 1e4;  // motion does not matter without overlap
    HertzMindlin::History h{1e-9, -2e-9, 0};
    HertzMindlin::Load L{1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
    HertzMindlin::eval(g, prm, h, 1e-9, L);
    EXPECT_EQ(L.fx, 0.0);
    EXPECT_EQ(L.fy, 0.0);
    EXPECT_EQ(L.fz, 0.0);
    EXPECT_EQ(L.mix, 0.0);
    EXPECT_EQ(L.miy, 0.0);
    EXPECT_EQ(L.miz, 0.0);
    EXPECT_EQ(L.mjx, 0.0);
    EXPECT_EQ(L.mjy, 0.0);
    EXPECT_EQ(L.mjz, 0.0);
    EXPECT_EQ(L.dissipated, 0.0);
    EXPECT_EQ(h.tx, 0.0);
    EXPECT_EQ(h.ty, 0.0);
    EXPECT_EQ(h.tz, 0.0);
    EXPECT_EQ(HertzMindlin::energy(g, prm, {1e-9, 0, 0}), 0.0);
  }
}

/// Head-on collision of two free unequal spheres through the engine; returns the ratio of the
/// separating to the approaching normal relative speed and the contact duration.
struct Collision {
  double ratio = 0, duration_s = 0, t_hertz_s = 0;
};
Collision head_on(double e) {
  // Two particles: extra OpenMP threads only add barrier cost (thread independence is checked in
  // test_determinism.cpp). The previous thread count is restored on return.
  struct OneThread {
    int saved = parallel::threads();
    OneThread() { parallel::set_threads(1); }
    ~OneThread() { parallel::set_threads(saved); }
  } one_thread;
  const double ri = 12e-6, rj = 18e-6, v0 = 1.0;
  const double mi = mass(ri), mj = mass(rj), ms = mi * mj / (mi + mj), Rs = ri * rj / (ri + rj);
  Model probe = testing::alumina_model(1.0);
  const double Es = probe.pp(0, 0).E_star_Pa;
  // Hertz contact duration 2.868 (m*^2 / (R* E*^2 v))^(1/5) for an elastic impact at speed v.
  const double tc = 2.868 * std::pow(ms * ms / (Rs * Es * Es * v0), 0.2);
  Model m = testing::alumina_model(tc / 100, e, 0.0);
  State s;
  const Vec3 n = Vec3{1, 2, 2} / 3.0;
  const double gap = 0.2e-6;
  s.particles.add(1, {0, 0, 0}, ri, ri, kRho);
  s.particles.add(2, n * (ri + rj + gap), rj, rj, kRho);
  s.particles.set_vel(0, n * 0.6 * v0);
  s.particles.set_vel(1, n * -0.4 * v0);
  Engine eng(m, s);
  Collision c;
  c.t_hertz_s = tc;
  bool touched = false;
  std::int64_t in_contact = 0;
  for (int k = 0; k < 100000; ++k) {
    eng.step();
    const Vec3 d = s.particles.pos(1) - s.particles.pos(0);
    const bool overlap = norm(d) < ri + rj;
    touched = touched || overlap;
    in_contact += overlap ? 1 : 0;
    if (touched && !overlap) break;
  }
  EXPECT_TRUE(touched);
  const Vec3 dv = s.particles.vel(1) - s.particles.vel(0);
  c.ratio = dot(dv, n) / v0;
  c.duration_s = static_cast<double>(in_contact) * m.dt_s;
  // Head-on and frictionless: no tangential motion, no spin.
  EXPECT_LT(norm(dv - n * dot(dv, n)), 1e-9 * v0);
  EXPECT_EQ(norm(s.particles.omega(0)) + norm(s.particles.omega(1)), 0.0);
  return c;
}

TEST(HertzMindlin, head_on_collision_rebounds_with_velocity_ratio_e) {
  for (double e : {0.5, 0.8, 1.0}) {
    const Collision c = head_on(e);
    EXPECT_NEAR(c.ratio, e, 0.02 * e) << "restitution " << e;
    if (e == 1.0) {
      // Undamped: the contact lasts the Hertz duration (resolution one step = 1% of it).
      EXPECT_NEAR(c.duration_s, c.t_hertz_s, 0.02 * c.t_hertz_s);
    }
  }
}

/// A pair held at a fixed overlap whose contact point slides at a constant speed along t; the law
/// is stepped directly, so its dt only sets how many steps the spring takes to reach the cone.
struct Slider {
  double mu, dt, vt;
  Model m;
  HertzMindlin::Params prm;
  HertzMindlin::Geometry g;
  Vec3 n = Vec3{2, -1, 2} / 3.0, t = Vec3{1, 2, 0} / std::sqrt(5.0);  // t perpendicular to n
  double Rs = kRi * kRj / (kRi + kRj), d = 1e-3 * Rs, St, Fn, lim;
  int stick_steps;
  Slider(double restitution, double mu_, double vt_, double dt_)
      : mu(mu_), dt(dt_), vt(vt_), m(testing::alumina_model(dt_, restitution, mu_)) {
    prm = params(m);
    g = at_rest(n * (kRi + kRj - d), kRi, kRj);
    g.dvx = vt * t.x, g.dvy = vt * t.y, g.dvz = vt * t.z;  // no normal motion
    St = 8.0 * prm.G_star * std::sqrt(Rs * d);
    Fn = 4.0 / 3.0 * prm.E_star * std::sqrt(Rs) * std::pow(d, 1.5);
    lim = mu * Fn;
    // Steps until the spring alone reaches the cone, at v_t dt per step.
    stick_steps = static_cast<int>(lim / (St * vt * dt));
  }
};

TEST(HertzMindlin, sliding_contact_stays_on_the_coulomb_cone_with_spring_rescaled_onto_it) {
  Slider sl(0.9, 0.5, 2e-3, 1e-9);  // beta != 0: damping acts tangentially too
  const Vec3 n = sl.n, t = sl.t;
  ASSERT_NEAR(dot(n, t), 0.0, 1e-15);
  ASSERT_GT(sl.stick_steps, 200);
  HertzMindlin::History h{0, 0, 0};
  bool slid = false;
  for (int k = 1; k <= 3 * sl.stick_steps; ++k) {
    HertzMindlin::Load L;
    HertzMindlin::eval(sl.g, sl.prm, h, sl.dt, L);
    const Vec3 F{L.fx, L.fy, L.fz}, H{h.tx, h.ty, h.tz};
    const double fn = dot(F, n);
    const Vec3 Ft = F - n * fn;
    ASSERT_NEAR(fn, sl.Fn, 1e-9 * sl.Fn);
    ASSERT_LE(norm(Ft), sl.lim * (1 + 1e-12)) << "step " << k;         // Coulomb cone
    ASSERT_LE(sl.St * norm(H), sl.lim * (1 + 1e-12)) << "step " << k;  // spring inside it
    ASSERT_LT(std::fabs(dot(H, n)), 1e-12 * norm(H)) << "step " << k;  // tangent plane
    // The tangential force opposes the sliding.
    ASSERT_LT(dot(Ft, t), 0.0);
    ASSERT_LT(norm(Ft - t * dot(Ft, t)), 1e-12 * norm(Ft));
    if (k <= sl.stick_steps / 2) {
      // Sticking: Mindlin spring S_t = 8 G* a on d_t = v_t k dt, plus the Tsuji damping.
      const double cd = HertzMindlin::kDamp * sl.prm.beta * std::sqrt(sl.St * sl.g.m_eff);
      const double expect = sl.St * sl.vt * sl.dt * k - cd * sl.vt;
      ASSERT_NEAR(-dot(Ft, t), expect, 1e-9 * expect) << "step " << k;
      ASSERT_NEAR(norm(H), sl.vt * sl.dt * k, 1e-9 * sl.vt * sl.dt * k);
    }
    if (k > sl.stick_steps + 2) {
      // Sliding: the force is on the cone, and the spring alone sits on it.
      slid = true;
      ASSERT_NEAR(norm(Ft), sl.lim, 1e-12 * sl.lim) << "step " << k;
      ASSERT_NEAR(sl.St * norm(H), sl.lim, 1e-12 * sl.lim) << "step " << k;
    }
  }
  EXPECT_TRUE(slid);
}

TEST(HertzMindlin, steady_sliding_dissipates_the_friction_work) {
  // In steady sliding the spring energy is constant, so the energy dissipated equals the work of
  // the contact force on the sliding, mu Fn v_t dt per step (the force sits on the cone). The
  // discrete spring adds 1/2 S_t (v_t dt)^2 per step, a relative 1/(2 stick_steps) = 2.5e-4 here;
  // the tolerance 1e-3 covers that. e = 0.5 and v_t = 5 cm/s: the Tsuji damping force would be
  // about 11% of the cone, but the cone cuts it, so it must not add to the dissipation.
  Slider sl(0.5, 0.5, 0.05, 2.5e-11);
  ASSERT_GT(sl.stick_steps, 1000);
  HertzMindlin::History h{0, 0, 0};
  double diss = 0, work = 0;
  for (int k = 1; k <= 3 * sl.stick_steps; ++k) {
    HertzMindlin::Load L;
    HertzMindlin::eval(sl.g, sl.prm, h, sl.dt, L);
    if (k > 2 * sl.stick_steps) {
      diss += L.dissipated;
      // Work taken from the sliding: -F_t . v_t dt (force on j, v_t of j relative to i).
      work += -(L.fx * sl.g.dvx + L.fy * sl.g.dvy + L.fz * sl.g.dvz) * sl.dt;
    }
  }
  ASSERT_GT(work, 0.0);
  EXPECT_NEAR(work, sl.lim * sl.vt * sl.dt * sl.stick_steps, 1e-9 * work);
  EXPECT_NEAR(diss, work, 1e-3 * work);
}

TEST(HertzMindlin, history_turns_with_the_contact_keeping_its_length_in_the_tangent_plane) {
  // The pair turns rigidly about an axis perpendicular to the normal: the contact point has no
  // relative velocity, so the history must only be carried into the new tangent plane.
  const double dt = 1e-9;
  const Model m = testing::alumina_model(dt, 1.0, 10.0);  // mu large: no slip
  const HertzMindlin::Params prm = params(m);
  const double rsum = kRi + kRj, Rs = kRi * kRj / rsum, d = 1e-3 * Rs, dist = rsum - d;
  const Vec3 axis{0, 0, 1};
  const double Omega = 1e5;                                 // rad/s, 1e-4 rad per step
  const Vec3 h0 = Vec3{0, 1, 1} * (1e-9 / std::sqrt(2.0));  // half along axis, half along motion
  HertzMindlin::History h{h0.x, h0.y, h0.z};
  const int nsteps = 5000;  // turns 0.5 rad
  for (int k = 1; k <= nsteps; ++k) {
    const double phi = Omega * dt * k;
    const Vec3 n{std::cos(phi), std::sin(phi), 0};
    const Vec3 dv = cross(axis * Omega, n * dist);
    HertzMindlin::Geometry g = at_rest(n * dist, kRi, kRj);
    g.dvx = dv.x, g.dvy = dv.y, g.dvz = dv.z;
    g.wiz = g.wjz = Omega;
    HertzMindlin::Load L;
    HertzMindlin::eval(g, prm, h, dt, L);
    const Vec3 H{h.tx, h.ty, h.tz};
    ASSERT_NEAR(norm(H), norm(h0), 1e-12 * norm(h0)) << "step " << k;
    ASSERT_LT(std::fabs(dot(H, n)), 1e-12 * norm(H)) << "step " << k;
    // No relative motion, so the tangential force is the spring alone: -S_t d_t.
    const Vec3 F{L.fx, L.fy, L.fz};
    const double St = 8.0 * prm.G_star * std::sqrt(Rs * (rsum - norm(n * dist)));
    ASSERT_LT(norm((F - n * dot(F, n)) + H * St), 1e-9 * St * norm(H)) << "step " << k;
  }
  // It follows the rigid rotation: the axial part is kept, the in-plane part turned by 0.5 rad.
  // Projection and rescale per step err by O(angle * step angle) = 5e-5 here.
  const double phi = Omega * dt * nsteps;
  const Vec3 rotated = Vec3{-std::sin(phi), std::cos(phi), 0} * h0.y + axis * h0.z;
  EXPECT_LT(norm(Vec3{h.tx, h.ty, h.tz} - rotated), 10 * phi * Omega * dt * norm(h0));
}

TEST(HertzMindlin, elastic_frictionless_evaluation_gives_the_full_evaluation_s_force_to_the_bit) {
  // e = 1 and mu = 0, as in the generator's compaction: the lean evaluation needs no velocities,
  // and its force must be eval's to the last bit, whatever the relative motion.
  const Model m = testing::alumina_model(1e-9, 1.0, 0.0);
  const HertzMindlin::Params prm = params(m);
  ASSERT_TRUE(HertzMindlin::is_elastic_frictionless(prm));
  EXPECT_FALSE(HertzMindlin::is_elastic_frictionless(params(testing::alumina_model(1e-9, 0.9))));
  EXPECT_FALSE(
      HertzMindlin::is_elastic_frictionless(params(testing::alumina_model(1e-9, 1.0, 0.3))));
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int touching = 0;
  for (int t = 0; t < 2000; ++t) {
    const double ri = kRi * (1 + 0.5 * u(rng)), rj = kRj * (1 + 0.5 * u(rng));
    // Directions of every sign, some exactly along an axis (signed zeros in the normal).
    Vec3 d{u(rng), u(rng), u(rng)};
    if (t % 7 == 0) d.y = 0.0, d.z = (t % 14 == 0) ? -0.0 : 0.0;
    d = d / norm(d) * ((ri + rj) * (1.0 + 0.02 * u(rng)));
    const HertzMindlin::Geometry g{d.x,      d.y,      d.z,      ri,       rj,
                                   u(rng),   u(rng),   u(rng),   1e3 * u(rng), 1e3 * u(rng),
                                   1e3 * u(rng), 1e3 * u(rng), 1e3 * u(rng), 1e3 * u(rng),
                                   mass(ri) * mass(rj) / (mass(ri) + mass(rj))};
    HertzMindlin::History h{0, 0, 0};
    HertzMindlin::Load full;
    HertzMindlin::eval(g, prm, h, 1e-9, full);
    double dist = 0, f_lean[3];
    const bool touch = HertzMindlin::eval_elastic_frictionless(d.x, d.y, d.z, ri, rj, prm, dist,
                                                               f_lean[0], f_lean[1], f_lean[2]);
    const double f_full[3] = {full.fx, full.fy, full.fz};
    EXPECT_EQ(std::memcmp(f_full, f_lean, sizeof f_full), 0) << t;
    const double mom[6] = {full.mix, full.miy, full.miz, full.mjx, full.mjy, full.mjz};
    for (double q : mom) EXPECT_EQ(q, 0.0) << t;  // eval's moments: (signed) zeros
    EXPECT_EQ(h.tx, 0.0);
    EXPECT_EQ(dist, std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z)) << t;
    EXPECT_EQ(touch, full.fx != 0 || full.fy != 0 || full.fz != 0) << t;
    if (touch) ++touching;
  }
  EXPECT_GT(touching, 500);
  EXPECT_LT(touching, 1500);
}

}  // namespace
}  // namespace flexdem
