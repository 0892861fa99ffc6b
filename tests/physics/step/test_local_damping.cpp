// Cundall's local non-viscous damping (Model::local_damping; Cundall 1987, Potyondy & Cundall
// 2004): each force component of a free particle loses alpha |F| against its velocity.
//
// A bonded pair, one sphere held and the other launched along the bond at v0 from the bond's rest
// state, is a linear oscillator m x'' = -k x with k = kn A_b and omega = sqrt(k/m). Moving out
// (force against the motion) the force is (1 + alpha) k x, moving in (along it) (1 - alpha) k x,
// so energy conservation on each quarter cycle gives the turning points exactly, for any period:
// (1 + alpha) k A1^2 = m v0^2, and on the far side (1 + alpha) A2^2 = (1 - alpha) A1^2. The
// energy lost is booked as dissipated.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "analysis/energy.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

constexpr double kR = 15e-6, kGap = 1e-6;  // no Hertz force while bonded (A0 << gap)
constexpr double kKn = 1e15, kKt = 1e15 / 1.16, kRb = 11e-6, kRho = 3980.0;
constexpr double kV0 = 1e-3;  // launch speed [m/s]: amplitude v0/omega, about 0.03 um << gap

struct Turns {
  double A1 = 0, A2 = 0;          // the first two turning points, from the rest length [m]
  double A_free = 0;              // v0 / omega [m]
  double E0 = 0;                  // kinetic energy at launch [J]
  double E2 = 0;                  // kinetic + elastic at the second turning point [J]
  double dissipated = 0;          // booked by the damping up to there [J]
};

Turns launch(double alpha) {
  const double m = kRho * 4.0 / 3.0 * std::numbers::pi * kR * kR * kR;
  const double k = kKn * std::numbers::pi * kRb * kRb;
  const double omega = std::sqrt(k / m);
  Model model = testing::alumina_model(2 * std::numbers::pi / omega / 4000);
  model.local_damping = alpha;
  State s;
  s.particles.add(1, {0, 0, 0}, kR, kR, kRho);
  s.particles.add(2, {2 * kR + kGap, 0, 0}, kR, kR, kRho);
  s.particles.motion[0] = Motion::prescribed;
  testing::bond(model, s, 0, 1, kKn, kKt, kRb);  // at rest at this distance
  s.particles.set_vel(1, {kV0, 0, 0});
  Turns t;
  t.A_free = kV0 / omega;
  Engine e(model, s);
  update_energy(model, s);
  t.E0 = s.energy.total();
  const double x_rest = 2 * kR + kGap;
  // Step until the velocity changes sign, twice: the turning points out and in.
  double v_prev = kV0;
  int turns = 0;
  for (int n = 0; n < 8000 && turns < 2; ++n) {
    const double x_prev = s.particles.x[1];
    e.step();
    const double v = s.particles.vx[1];
    if ((v_prev > 0) != (v > 0)) {
      // The turning point between the two steps: the larger excursion of the two positions.
      const double x = std::abs(s.particles.x[1] - x_rest) > std::abs(x_prev - x_rest)
                           ? s.particles.x[1] : x_prev;
      (turns == 0 ? t.A1 : t.A2) = x - x_rest;
      ++turns;
    }
    v_prev = v;
  }
  update_energy(model, s);
  t.E2 = s.energy.kinetic_translational + s.energy.kinetic_rotational + s.energy.bond_elastic +
         s.energy.contact_elastic;
  t.dissipated = s.energy.dissipated;
  return t;
}

TEST(LocalDamping, a_launched_bond_oscillator_turns_where_the_quarter_cycle_energies_say) {
  for (double alpha : {0.0, 0.3, 0.7}) {
    const Turns t = launch(alpha);
    const double A1 = t.A_free / std::sqrt(1 + alpha);
    const double A2 = -A1 * std::sqrt((1 - alpha) / (1 + alpha));
    // The turning point is the nearer of two steps (dt = T/4000: the peak is flat to a relative
    // 1e-6 there) and velocity Verlet's amplitude error at this dt is smaller still.
    EXPECT_NEAR(t.A1 / A1, 1.0, 1e-4) << "alpha = " << alpha;
    EXPECT_NEAR(t.A2 / A2, 1.0, 1e-4) << "alpha = " << alpha;
  }
}

TEST(LocalDamping, the_energy_it_takes_is_booked_as_dissipated) {
  for (double alpha : {0.0, 0.7}) {
    const Turns t = launch(alpha);
    if (alpha == 0) {
      EXPECT_EQ(t.dissipated, 0.0);
      continue;
    }
    // What is left at the second turn: (1 - alpha) / (1 + alpha)^2 of the launch energy.
    EXPECT_NEAR(t.E2 / t.E0, (1 - alpha) / ((1 + alpha) * (1 + alpha)), 1e-3);
    EXPECT_NEAR(t.dissipated, t.E0 - t.E2, 1e-3 * t.E0);
  }
}

TEST(LocalDamping, a_steady_motion_with_no_force_is_not_slowed) {
  // The damping acts on the unbalanced force only: a free sphere gliding at constant velocity
  // keeps it exactly (the viscous damping would slow it at rate gamma).
  Model model = testing::alumina_model(1e-9);
  model.local_damping = 0.7;
  State s;
  s.particles.add(1, {0, 0, 0}, kR, kR, kRho);
  s.particles.set_vel(0, {1e-3, -2e-3, 0.5e-3});
  Engine e(model, s);
  for (int k = 0; k < 100; ++k) e.step();
  EXPECT_EQ(s.particles.vx[0], 1e-3);
  EXPECT_EQ(s.particles.vy[0], -2e-3);
  EXPECT_EQ(s.particles.vz[0], 0.5e-3);
  EXPECT_EQ(s.energy.dissipated, 0.0);
}

}  // namespace
}  // namespace flexdem
