// The parallel bond's own failure check (spec §8, Potyondy & Cundall 2004): rim stresses from the
// bond's loads, and the criterion with its mode. Law level only: breaking bonds in a run, and what
// a broken pair does afterwards, belong to the engine (issue 12, part 2).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "laws/parallel_bond.hpp"

namespace flexdem {
namespace {

using laws::ParallelBond;
using Failure = ParallelBond::Failure;

constexpr double kRb = 11e-6;
const double kA = std::numbers::pi * kRb * kRb;
const double kIb = std::numbers::pi * std::pow(kRb, 4) / 4, kJ = 2 * kIb;
const ParallelBond::Params kParams{1e15, 1e15 / 1.16, kRb, 0.0};

ParallelBond::History loads(double T, double fs, double mn, double ms) {
  // Shear force and bending moment along oblique directions perpendicular to n = x.
  const double c = std::sqrt(0.5);
  return {T, 0.0, fs * c, fs * c, mn, 0.0, -ms * c, ms * c, 1.0, 0.0, 0.0};
}

TEST(ParallelBondFailure, rim_stresses_are_T_over_A_plus_Ms_rb_over_Ib_and_Fs_over_A_plus_Mn_rb_over_J) {
  const double T = 0.7, fs = 0.3, mn = 2e-7, ms = 5e-7;
  const auto r = ParallelBond::rim_stress(kParams, loads(T, fs, mn, ms));
  EXPECT_NEAR(r.sigma_max, T / kA + ms * kRb / kIb, 1e-12 * r.sigma_max);
  EXPECT_NEAR(r.tau_max, fs / kA + mn * kRb / kJ, 1e-12 * r.tau_max);
  // The sign of the moments and of the shear force does not matter; that of T does.
  const auto m = ParallelBond::rim_stress(kParams, loads(T, -fs, -mn, -ms));
  EXPECT_DOUBLE_EQ(m.sigma_max, r.sigma_max);
  EXPECT_DOUBLE_EQ(m.tau_max, r.tau_max);
  const auto c = ParallelBond::rim_stress(kParams, loads(-T, 0, 0, 0));
  EXPECT_NEAR(c.sigma_max, -T / kA, 1e-12 * T / kA);  // compression: negative
}

TEST(ParallelBondFailure, criterion_breaks_on_sigma_c_or_tau_c_and_names_tension_when_both_hold) {
  const ParallelBond::Strength s{30e6, 20e6};
  EXPECT_EQ(ParallelBond::failure({29.9e6, 19.9e6}, s), Failure::none);
  EXPECT_EQ(ParallelBond::failure({30e6, 0.0}, s), Failure::tension);  // >= breaks
  EXPECT_EQ(ParallelBond::failure({0.0, 20e6}, s), Failure::shear);
  EXPECT_EQ(ParallelBond::failure({31e6, 25e6}, s), Failure::tension);
  // Compression is not a failure mode: a compressed bond needs bending or shear to break.
  EXPECT_EQ(ParallelBond::failure({-1e9, 0.0}, s), Failure::none);
}

TEST(ParallelBondFailure, bond_pulled_at_constant_speed_fails_at_the_step_where_T_over_A_crosses_sigma_c) {
  // Two spheres pulled apart along x at speed v: each step adds kn A v dt to T, so the first
  // step with T/A >= sigma_c is k* = ceil(sigma_c / (kn v dt)).
  const double ri = 15e-6, rj = 12e-6, gap = 2e-6, v = 1e-3, dt = 1e-9;
  const double sigma_c = 30e6;
  const ParallelBond::Strength s{sigma_c, 1e300};
  ParallelBond::History h{0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0};
  double x = ri + rj + gap;
  const long expect = static_cast<long>(std::ceil(sigma_c / (kParams.kn * v * dt)));
  long broke = -1;
  for (long k = 1; k <= 2 * expect && broke < 0; ++k) {
    x += v * dt;
    const ParallelBond::Geometry g{x, 0, 0, ri, rj, v, 0, 0, 0, 0, 0, 0, 0, 0};
    ParallelBond::Load out;
    ParallelBond::eval(g, kParams, h, dt, out);
    if (ParallelBond::failure(ParallelBond::rim_stress(kParams, h), s) != Failure::none) broke = k;
  }
  // Within one step: T accumulates in floating point, so the crossing can move by one step.
  EXPECT_NEAR(static_cast<double>(broke), static_cast<double>(expect), 1.0);
  EXPECT_GT(expect, 100);  // the test resolves the crossing
}

TEST(ParallelBondFailure, bent_bond_fails_where_Ms_rb_over_Ib_crosses_sigma_c_and_twisted_bond_on_tau_c) {
  // Relative rotation rate w about y (bending) or x (twisting), positions held.
  const double ri = 15e-6, rj = 15e-6, gap = 1e-6, w = 10.0, dt = 1e-9;
  const double sigma_c = 30e6, tau_c = 20e6;
  const ParallelBond::Strength s{sigma_c, tau_c};
  for (int axis : {1, 0}) {
    ParallelBond::History h{0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0};
    // Bending: |Ms| grows by kn I_b w dt per step, sigma = |Ms| rb/I_b = kn rb w dt k;
    // twisting: |Mn| grows by kt J w dt, tau = kt rb w dt k.
    const double per_step = axis == 1 ? kParams.kn * kRb * w * dt : kParams.kt * kRb * w * dt;
    const long expect = static_cast<long>(std::ceil((axis == 1 ? sigma_c : tau_c) / per_step));
    long broke = -1;
    Failure mode = Failure::none;
    for (long k = 1; k <= 2 * expect && broke < 0; ++k) {
      // Antisymmetric spins about the bond's middle, so the bond point does not move.
      const double wi = -0.5 * w, wj = 0.5 * w;
      const ParallelBond::Geometry g{ri + rj + gap, 0, 0, ri, rj, 0, 0, 0,
                                     axis == 0 ? wi : 0, axis == 1 ? wi : 0, 0,
                                     axis == 0 ? wj : 0, axis == 1 ? wj : 0, 0};
      ParallelBond::Load out;
      ParallelBond::eval(g, kParams, h, dt, out);
      mode = ParallelBond::failure(ParallelBond::rim_stress(kParams, h), s);
      if (mode != Failure::none) broke = k;
    }
    EXPECT_NEAR(static_cast<double>(broke), static_cast<double>(expect), 1.0) << "axis " << axis;
    EXPECT_EQ(mode, axis == 1 ? Failure::tension : Failure::shear) << "axis " << axis;
  }
}

}  // namespace
}  // namespace flexdem
