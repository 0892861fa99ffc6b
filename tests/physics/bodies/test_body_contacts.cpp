// Particle–support contacts (spec §2): Hertz with the equivalent radius R_e = sqrt(R' R'') for a
// cylinder (R' = (1/r + 1/R)^-1 across the axis, R'' = r along it) and R_e = r for a plane; the
// reaction on the body equals minus the force on the particle.
#include <gtest/gtest.h>

#include <cmath>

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

}  // namespace
}  // namespace flexdem
