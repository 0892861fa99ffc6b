// Particle–support contacts (spec §2): Hertz with the equivalent radius R_e = sqrt(R' R'') for a
// cylinder (R' = (1/r + 1/R)^-1 across the axis, R'' = r along it) and R_e = r for a plane; the
// reaction on the body equals minus the force on the particle.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <random>

#include "bodies/body_contacts.hpp"
#include "laws/hertz_mindlin.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

constexpr double kR = 15e-6, kCyl = 100e-6, kOverlap = 1e-8;

Model model_with(BodyShape b) {
  Model m = testing::alumina_model(1e-10);
  m.bodies.push_back(std::move(b));
  m.finalize_pairs(1.0, 0.0);
  return m;
}

TEST(BodyContacts, cylinder_force_uses_equivalent_radius_sqrt_of_principal_radii) {
  BodyShape cyl;
  cyl.kind = BodyKind::cylinder;
  cyl.radius_m = kCyl;
  cyl.length_m = 1e-3;
  const Model m = model_with(cyl);
  State s;
  s.particles.add(0, {0, 0, kR + kCyl - kOverlap}, kR, kR, 3980);
  s.bodies.push_back(BodyState{});
  Engine e(m, s);
  const double Rp = 1.0 / (1.0 / kR + 1.0 / kCyl), Re = std::sqrt(Rp * kR);
  const double expected = 4.0 / 3.0 * m.bp(0, 0).E_star_Pa * std::sqrt(Re) * std::pow(kOverlap, 1.5);
  EXPECT_NEAR(s.particles.fz[0], expected, 1e-9 * expected);
  EXPECT_NEAR(s.particles.fx[0], 0.0, 1e-12 * expected);
  EXPECT_NEAR(s.bodies[0].force.z, -expected, 1e-9 * expected);
}

TEST(BodyContacts, cylinder_acts_only_within_its_length) {
  BodyShape cyl;
  cyl.kind = BodyKind::cylinder;
  cyl.radius_m = kCyl;
  cyl.length_m = 100e-6;
  const Model m = model_with(cyl);
  State s;
  s.particles.add(0, {0, 60e-6, kR + kCyl - kOverlap}, kR, kR, 3980);  // |y| > length/2
  s.bodies.push_back(BodyState{});
  Engine e(m, s);
  EXPECT_EQ(s.particles.fz[0], 0.0);
}

TEST(BodyContacts, plane_force_uses_the_particle_radius_and_its_normal) {
  BodyShape pl;
  pl.kind = BodyKind::plane;
  pl.normal = Vec3{1, 0, 0};
  const Model m = model_with(pl);
  State s;
  s.particles.add(0, {kR - kOverlap, 0, 0}, kR, kR, 3980);
  s.bodies.push_back(BodyState{});
  Engine e(m, s);
  const double expected = 4.0 / 3.0 * m.bp(0, 0).E_star_Pa * std::sqrt(kR) * std::pow(kOverlap, 1.5);
  EXPECT_NEAR(s.particles.fx[0], expected, 1e-9 * expected);
  EXPECT_NEAR(s.bodies[0].force.x, -expected, 1e-9 * expected);
}

TEST(BodyContacts, moving_plane_does_work_equal_to_force_times_displacement) {
  // A plane pushes a prescribed-still particle at constant speed: the work recorded by the body
  // equals the integral of its force over its displacement (trapezoid of the recorded forces).
  BodyShape pl;
  pl.kind = BodyKind::plane;
  pl.normal = Vec3{0, 0, 1};
  const Model m = model_with(pl);
  State s;
  s.particles.add(0, {0, 0, kR}, kR, kR, 3980);
  s.particles.motion[0] = Motion::prescribed;
  BodyState bs;
  bs.velocity = Vec3{0, 0, 1e-3};
  s.bodies.push_back(bs);
  Engine e(m, s);
  double work = 0, f_prev = 0;
  for (int k = 0; k < 200; ++k) {
    e.step();
    const double f = -s.bodies[0].force.z;  // force on the particle, +z
    work += 0.5 * (f + f_prev) * 1e-3 * m.dt_s;
    f_prev = f;
  }
  ASSERT_GT(work, 0.0);
  EXPECT_NEAR(s.bodies[0].work_J, work, 0.02 * work);
}

TEST(BodyContacts, the_group_test_never_skips_a_sphere_that_touches_a_body) {
  // body_may_touch_box is the conservative test body_contacts runs for groups of 64 particles:
  // for random boxes, radii and bodies (planes of any orientation, cylinders), every sphere in
  // the box that body_geometry finds touching must be in a box the test keeps.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int touching = 0, skipped = 0;
  for (int t = 0; t < 400; ++t) {
    BodyShape sh;
    BodyState bs;
    bs.position = Vec3{1e-4 * u(rng), 1e-4 * u(rng), 1e-4 * u(rng)};
    if (t % 2 == 0) {
      sh.kind = BodyKind::cylinder, sh.radius_m = 1e-4 * (1.2 + u(rng)), sh.length_m = 3e-4;
    } else {
      sh.kind = BodyKind::plane;
      Vec3 nrm = t % 6 == 1 ? Vec3{0, 0, 1} : Vec3{u(rng), u(rng), u(rng)};
      sh.normal = nrm / norm(nrm);
    }
    const double c[3] = {2e-4 * u(rng), 2e-4 * u(rng), 2e-4 * u(rng)};
    const double half = 4e-5 * (1.1 + u(rng));
    const double lo[3] = {c[0] - half, c[1] - half, c[2] - half};
    const double hi[3] = {c[0] + half, c[1] + half, c[2] + half};
    const double r_max = 2e-5;
    const bool keep = body_may_touch_box(sh, bs, lo, hi, r_max);
    for (int q = 0; q < 200; ++q) {
      const double x = c[0] + half * u(rng), y = c[1] + half * u(rng), z = c[2] + half * u(rng);
      const double r = r_max * (0.5 + 0.5 * std::fabs(u(rng)));
      double dn, Re;
      Vec3 n;
      if (!body_geometry(sh, bs, x, y, z, r, dn, n, Re)) continue;
      ++touching;
      EXPECT_TRUE(keep) << t << " " << q;
    }
    if (!keep) ++skipped;
  }
  EXPECT_GT(touching, 1000);  // the cases are not trivial either way
  EXPECT_GT(skipped, 50);
}

TEST(BodyContacts, six_walls_give_every_particle_its_own_loop_s_force_to_the_bit) {
  // A box of six planes around a random cloud, some spheres pressed into the walls: the forces
  // body_contacts adds (with its groups skipped) are those of a plain loop over every particle
  // and body in body order, bit for bit, and so are the walls' reactions.
  Model m = testing::alumina_model(1e-9);
  const double half = 200e-6;
  for (int k = 0; k < 6; ++k) {
    BodyShape b;
    b.kind = BodyKind::plane;
    Vec3 nrm{0, 0, 0};
    (k / 2 == 0 ? nrm.x : k / 2 == 1 ? nrm.y : nrm.z) = (k % 2 == 0) ? 1.0 : -1.0;
    b.normal = nrm;
    m.bodies.push_back(b);
  }
  m.finalize_pairs(1.0, 0.0);
  State s;
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 3000; ++k) {
    const double r = 10e-6 * (1.5 + 0.5 * u(rng));
    s.particles.add(k, {(half + 0.3 * r) * u(rng), (half + 0.3 * r) * u(rng),
                        (half + 0.3 * r) * u(rng)},
                    r, r, 3980);
  }
  // Storage along x, so that the groups of 64 are slabs and most of them reach only some walls.
  std::vector<std::size_t> order(s.particles.size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(),
            [&](auto a, auto b) { return s.particles.x[a] < s.particles.x[b]; });
  State sorted;
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::size_t a = order[k];
    sorted.particles.add(static_cast<std::int64_t>(k), s.particles.pos(a), s.particles.radius[a],
                         s.particles.radius[a], 3980);
    sorted.particles.vz.back() = 1e-3 * u(rng);
  }
  for (int k = 0; k < 6; ++k) {
    BodyState bs;
    Vec3 pos{0, 0, 0};
    (k / 2 == 0 ? pos.x : k / 2 == 1 ? pos.y : pos.z) = (k % 2 == 0) ? -half : half;
    bs.position = pos;
    sorted.bodies.push_back(bs);
  }
  Particles& p = sorted.particles;
  const std::size_t n = p.size();
  for (std::size_t a = 0; a < n; ++a) p.fx[a] = 1e-3 * u(rng), p.fy[a] = 0, p.fz[a] = 0;
  const Particles before = p;
  body_contacts(m, sorted);
  int touching = 0;
  for (std::size_t a = 0; a < n; ++a) {
    double f[3] = {before.fx[a], before.fy[a], before.fz[a]};
    for (std::size_t k = 0; k < 6; ++k) {
      double dn, Re;
      Vec3 nrm;
      if (!body_geometry(m.bodies[k], sorted.bodies[k], p.x[a], p.y[a], p.z[a], p.radius[a], dn,
                         nrm, Re))
        continue;
      ++touching;
      double Sn;
      const double fn = laws::HertzBody::normal_force(m.bp(k, 0).E_star_Pa, m.bp(k, 0).beta, Re,
                                                      dn, p.mass(a), dot(p.vel(a), nrm), Sn);
      f[0] += nrm.x * fn, f[1] += nrm.y * fn, f[2] += nrm.z * fn;
    }
    const double got[3] = {p.fx[a], p.fy[a], p.fz[a]};
    ASSERT_EQ(std::memcmp(f, got, sizeof f), 0) << "particle " << a;
  }
  EXPECT_GT(touching, 300);
  EXPECT_LT(touching, 1500);
}

}  // namespace
}  // namespace flexdem
