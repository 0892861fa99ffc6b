// Two bonded equal spheres under tiny prescribed motions (spec §6): the loads give the axial,
// shear, twist and bending stiffnesses kn A, kt A, kt J and kn I_b; loads are equal and opposite
// and the total moment vanishes.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "step/engine.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

constexpr double kR = 15e-6;    // sphere radius [m]
constexpr double kGap = 1e-6;   // surface gap, so no Hertz force engages [m]
constexpr double kKn = 1e15, kKt = 1e15 / 1.16, kRb = 11e-6;
constexpr double kDt = 1e-9;
const double kA = std::numbers::pi * kRb * kRb, kIb = std::numbers::pi * std::pow(kRb, 4) / 4,
             kJ = std::numbers::pi * std::pow(kRb, 4) / 2;

struct Pair {
  Model model = testing::alumina_model(kDt);
  State state;
  Pair() {
    state.particles.add(1, {0, 0, 0}, kR, kR, 3980);
    state.particles.add(2, {2 * kR + kGap, 0, 0}, kR, kR, 3980);
    for (auto& mo : state.particles.motion) mo = Motion::prescribed;
    testing::bond(model, state, 0, 1, kKn, kKt, kRb);
  }
  /// Gives particle velocities/angular velocities, runs one step, returns the engine for readout.
  void step(Vec3 vi, Vec3 vj, Vec3 wi, Vec3 wj) {
    Engine e(model, state);
    state.particles.set_vel(0, vi), state.particles.set_vel(1, vj);
    state.particles.set_omega(0, wi), state.particles.set_omega(1, wj);
    e.step();
  }
  Vec3 F(std::size_t a) const { return state.particles.force(a); }
  Vec3 M(std::size_t a) const { return state.particles.torque(a); }
  /// Total moment about the origin: sum of x × F + M.
  Vec3 total_moment() const {
    Vec3 t;
    for (std::size_t a = 0; a < 2; ++a)
      t += cross(state.particles.pos(a), F(a)) + M(a);
    return t;
  }
};

constexpr double kU = 1e-4 * 2 * kR;  // |u| <= 1e-4 d (spec §6)

TEST(ParallelBondTwoSpheres, axial_stiffness_is_kn_A) {
  Pair p;
  p.step({0, 0, 0}, {kU / kDt, 0, 0}, {}, {});
  EXPECT_NEAR(-p.F(1).x / kU, kKn * kA, 1e-6 * kKn * kA);
  EXPECT_NEAR(p.F(0).x + p.F(1).x, 0.0, 1e-12 * kKn * kA * kU);
  EXPECT_LT(norm(p.total_moment()), 1e-12 * kKn * kA * kU * kR);
}

TEST(ParallelBondTwoSpheres, shear_stiffness_is_kt_A_with_rotations_held) {
  Pair p;
  p.step({0, 0, 0}, {0, kU / kDt, 0}, {}, {});
  EXPECT_NEAR(-p.F(1).y / kU, kKt * kA, 1e-6 * kKt * kA);
  EXPECT_LT(norm(p.F(0) + p.F(1)), 1e-12 * kKt * kA * kU);
  // The shear force's couple is carried by the moments: total moment is still zero.
  EXPECT_LT(norm(p.total_moment()), 1e-9 * kKt * kA * kU * kR);
}

TEST(ParallelBondTwoSpheres, twist_stiffness_is_kt_J) {
  Pair p;
  const double th = 1e-4;
  p.step({}, {}, {0, 0, 0}, {th / kDt, 0, 0});
  EXPECT_NEAR(-p.M(1).x / th, kKt * kJ, 1e-6 * kKt * kJ);
  EXPECT_NEAR(p.M(0).x / th, kKt * kJ, 1e-6 * kKt * kJ);
  EXPECT_LT(norm(p.F(0)) + norm(p.F(1)), 1e-12 * kKt * kJ * th / kR);
  EXPECT_LT(norm(p.total_moment()), 1e-12 * kKt * kJ * th);
}

TEST(ParallelBondTwoSpheres, bending_stiffness_is_kn_Ib_for_opposite_half_turns) {
  Pair p;
  const double th = 1e-4;
  // ±θ/2 about the same in-plane axis: the bond point does not shear.
  p.step({}, {}, {0, -0.5 * th / kDt, 0}, {0, 0.5 * th / kDt, 0});
  EXPECT_NEAR(-p.M(1).y / th, kKn * kIb, 1e-6 * kKn * kIb);
  EXPECT_NEAR(p.M(0).y / th, kKn * kIb, 1e-6 * kKn * kIb);
  EXPECT_LT(norm(p.F(1)), 1e-9 * kKn * kIb * th / kR);
  EXPECT_LT(norm(p.total_moment()), 1e-9 * kKn * kIb * th);
}

}  // namespace
}  // namespace flexdem
