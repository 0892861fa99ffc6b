// Bond failure in the engine (spec §8; Potyondy & Cundall 2004): two bonded spheres pulled, bent,
// sheared and twisted break at the step where their rim stress crosses the strength, in the
// right mode, and then behave as an ordinary Hertz–Mindlin pair; the energy balance closes with
// the energy the broken springs took away; a lattice beam of uniform strength in 3-point bending
// breaks first at mid-span in the bottom layer, at the load beam theory predicts, and does so
// bit-identically on 1 and 2 threads.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <numbers>
#include <vector>

#include "analysis/energy.hpp"
#include "core/parallel.hpp"
#include "integrate/time_step.hpp"
#include "scene/bonding.hpp"
#include "scene/lattice.hpp"
#include "step/engine.hpp"
#include "support/failure_lattice.hpp"
#include "support/scenes.hpp"
#include "tests_virtual/bending.hpp"

namespace flexdem {
namespace {

using L = Bonds::Law;
using Failure = L::Failure;

constexpr double kR = 15e-6, kGap = 1e-6;  // no Hertz force while bonded
constexpr double kKn = 1e15, kKt = 1e15 / 1.16, kRb = 11e-6;
constexpr double kInf = INFINITY;

struct Pair {
  Model model;
  State state;
  Pair(double dt, double sigma_c, double tau_c, bool prescribed = true)
      : model(testing::alumina_model(dt)) {
    state.particles.add(1, {0, 0, 0}, kR, kR, 3980);
    state.particles.add(2, {2 * kR + kGap, 0, 0}, kR, kR, 3980);
    if (prescribed)
      for (auto& mo : state.particles.motion) mo = Motion::prescribed;
    testing::bond(model, state, 0, 1, kKn, kKt, kRb);
    state.bonds.parallel().col[L::col_sigma_c][0] = sigma_c;
    state.bonds.parallel().col[L::col_tau_c][0] = tau_c;
  }
  void motion(Vec3 vi, Vec3 vj, Vec3 wi, Vec3 wj) {
    state.particles.set_vel(0, vi), state.particles.set_vel(1, vj);
    state.particles.set_omega(0, wi), state.particles.set_omega(1, wj);
  }
};

struct Broken {
  std::int64_t step = -1;
  BondBreak record{};
};

/// Steps until the bond breaks (at most max_steps).
Broken run_to_break(Engine& e, std::int64_t max_steps) {
  Broken b;
  for (std::int64_t k = 0; k < max_steps; ++k) {
    e.step();
    if (!e.last_breaks().empty()) {
      b.step = e.state().step;
      b.record = e.last_breaks().front();
      return b;
    }
  }
  return b;
}

const double kA = std::numbers::pi * kRb * kRb;

// Each case: the loading rate of the governing stress per step, and the strengths.
void expect_break_at_crossing(Pair& p, double stress_per_step, double strength, Failure mode) {
  Engine e(p.model, p.state);
  const auto expect = static_cast<std::int64_t>(std::ceil(strength / stress_per_step));
  ASSERT_GT(expect, 1000) << "the test must resolve the crossing";
  const Broken b = run_to_break(e, 2 * expect);
  ASSERT_GE(b.step, 0) << "no break";
  // The stress grows by a constant amount per step up to rounding in its sum (and, for shear,
  // the tiny change of geometry), so the first step past the strength is the predicted one.
  EXPECT_NEAR(static_cast<double>(b.step), static_cast<double>(expect), 0.001 * static_cast<double>(expect));
  EXPECT_EQ(b.record.mode, mode);
  EXPECT_EQ(b.record.id_i, 1);
  EXPECT_EQ(b.record.id_j, 2);
  const double governing = mode == Failure::tension ? b.record.sigma_max_Pa : b.record.tau_max_Pa;
  EXPECT_GE(governing, strength);
  EXPECT_LT(governing, strength + 1.01 * stress_per_step);
  EXPECT_EQ(p.state.bonds.parallel().intact[0], 0);
  // The bond point is the middle of the gap.
  EXPECT_NEAR(b.record.x, kR + 0.5 * kGap, 0.01 * kGap);
}

TEST(BondFailure, pulled_apart_the_bond_breaks_at_the_step_where_T_over_A_crosses_sigma_c) {
  const double dt = 1e-9, v = 1e-3, sigma_c = 3e6;
  Pair p(dt, sigma_c, kInf);
  p.motion({}, {v, 0, 0}, {}, {});
  // T/A grows by kn v dt per step.
  expect_break_at_crossing(p, kKn * v * dt, sigma_c, Failure::tension);
}

TEST(BondFailure, bent_by_opposite_rotations_it_breaks_where_Ms_rb_over_Ib_crosses_sigma_c) {
  const double dt = 1e-9, w = 10.0, sigma_c = 3e6;
  Pair p(dt, sigma_c, kInf);
  // Relative rotation w about y, no motion of the bond point (equal radii): |Ms| grows by
  // kn I_b w dt per step, so |Ms| rb / I_b by kn rb w dt.
  p.motion({}, {}, {0, -0.5 * w, 0}, {0, 0.5 * w, 0});
  expect_break_at_crossing(p, kKn * kRb * w * dt, sigma_c, Failure::tension);
}

TEST(BondFailure, sheared_it_breaks_where_Fs_over_A_crosses_tau_c) {
  const double dt = 1e-9, v = 1e-3, tau_c = 2e6;
  Pair p(dt, kInf, tau_c);
  p.motion({}, {0, v, 0}, {}, {});
  // |Fs| grows by kt A v dt per step; rotations are held, so no bending moment builds up.
  expect_break_at_crossing(p, kKt * v * dt, tau_c, Failure::shear);
}

TEST(BondFailure, twisted_it_breaks_where_Mn_rb_over_J_crosses_tau_c) {
  const double dt = 1e-9, w = 10.0, tau_c = 2e6;
  Pair p(dt, kInf, tau_c);
  // Relative rotation w about the bond axis: |Mn| grows by kt J w dt, |Mn| rb / J by kt rb w dt.
  p.motion({}, {}, {-0.5 * w, 0, 0}, {0.5 * w, 0, 0});
  expect_break_at_crossing(p, kKt * kRb * w * dt, tau_c, Failure::shear);
}

TEST(BondFailure, a_broken_pair_carries_no_tension_and_the_Hertz_force_when_pushed_together) {
  const double dt = 1e-9, v = 1e-3, sigma_c = 3e6;
  Pair p(dt, sigma_c, kInf);
  p.motion({}, {v, 0, 0}, {}, {});
  Engine e(p.model, p.state);
  ASSERT_GE(run_to_break(e, 10000).step, 0);
  // Still pulled apart: nothing acts any more.
  for (int k = 0; k < 10; ++k) e.step();
  EXPECT_EQ(p.state.particles.force(0).x, 0.0);
  EXPECT_EQ(p.state.particles.force(1).x, 0.0);
  EXPECT_EQ(norm(p.state.particles.torque(1)), 0.0);
  // The pair is a contact candidate now (it left the Verlet exclusions).
  bool listed = false;
  for (std::size_t c = 0; c < p.state.contacts.size(); ++c)
    listed = listed || (p.state.contacts.i[c] == 0 && p.state.contacts.j[c] == 1);
  EXPECT_TRUE(listed);
  // Pushed together at 1 m/s until the physical radii overlap: the elastic Hertz force
  // 4/3 E* sqrt(R*) d^(3/2) (restitution 1: no damping; frictionless, no tangential load).
  const double push = 1.0;
  p.motion({}, {-push, 0, 0}, {}, {});
  double max_overlap = 0;
  for (int k = 0; k < 1200; ++k) {
    e.step();
    const double ov = 2 * kR - (p.state.particles.x[1] - p.state.particles.x[0]);
    if (ov <= 0) {
      EXPECT_EQ(p.state.particles.force(1).x, 0.0) << "step " << k;
      continue;
    }
    max_overlap = std::max(max_overlap, ov);
    const double hertz = testing::hertz_k(p.model, kR, kR) * ov * std::sqrt(ov);
    EXPECT_NEAR(p.state.particles.force(1).x, hertz, 1e-9 * hertz) << "step " << k;
    EXPECT_NEAR(p.state.particles.force(0).x, -hertz, 1e-9 * hertz) << "step " << k;
  }
  EXPECT_GT(max_overlap, 50e-9);  // the check covered real overlaps
  EXPECT_EQ(p.state.bonds.parallel().intact[0], 0);  // and the bond stays broken
}

TEST(BondFailure, energy_balance_closes_with_the_energy_the_broken_springs_took_away) {
  // Two free spheres flying apart stretch their bond until it breaks; they fly on with what is
  // left. Kinetic + elastic + fracture stays the initial kinetic energy (velocity Verlet, dt far
  // below the pair's period of ~54 ns).
  const double dt = 1e-11, v0 = 0.01;
  Pair p(dt, 1e5, kInf, /*prescribed=*/false);
  p.motion({-v0, 0, 0}, {v0, 0, 0}, {}, {});
  Engine e(p.model, p.state);
  update_energy(p.model, p.state);
  const double E0 = p.state.energy.total();
  ASSERT_GT(E0, 0);
  std::int64_t broke = -1;
  double worst = 0;
  for (int k = 0; k < 20000; ++k) {
    e.step();
    if (!e.last_breaks().empty()) broke = p.state.step;
    update_energy(p.model, p.state);
    const Energy& en = p.state.energy;
    worst = std::max(worst, std::fabs(en.total() + en.dissipated + en.fracture - E0) / E0);
  }
  ASSERT_GT(broke, 0);
  const Energy& en = p.state.energy;
  EXPECT_GT(en.fracture, 0.01 * E0);   // the bond held real energy when it broke
  EXPECT_EQ(en.bond_elastic, 0.0);     // and holds none now
  EXPECT_LT(worst, 1e-5) << "worst relative balance error over the run";
  // The fracture energy is the springs' energy at the break: T^2 / (2 kn A) with T = sigma_c A
  // (within the last step's increment).
  const double T = 1e5 * kA;
  EXPECT_NEAR(en.fracture, T * T / (2 * kKn * kA), 0.01 * T * T / (2 * kKn * kA));
}

// ---- lattice beam of uniform strength in 3-point bending ----

using Beam = testing::FailureLattice;  // support/failure_lattice.hpp
constexpr double kD = Beam::kD;
constexpr int kNc = Beam::kNc;
constexpr double kSpan = Beam::kSpan, kSigmaC = Beam::kSigmaC;

struct LatticeRun {
  std::vector<BondBreak> first;      // the bonds of the first breaking step
  double f_first = 0;                // the upper support's force at that step [N]
  std::vector<BondBreak> all;        // every break
  std::uint64_t hash = 0;
  double balance = 0, body_work = 0, fracture = 0;
};

LatticeRun bend_lattice(int threads) {
  parallel::ScopedThreads team(threads);
  Beam beam(1.2e-6);
  Model& m = beam.m;
  State& s = beam.s;
  const bending::Spec& spec = beam.spec;
  m.viscous_damping_per_s = 1.5e5;  // about half critical for the first bending mode
  Engine e(m, s);
  m.dt_s = estimate_time_step(m, s, 0.5, 0.01).dt_s;
  update_energy(m, s);
  const double E0 = s.energy.total();
  LatticeRun out;
  bending::Progress pr;
  bending::run(spec, m, s, e, 1000, [](const bending::Record&) {}, pr,
               [&](const bending::Progress&) {
                 const auto& br = e.last_breaks();
                 if (!br.empty() && out.first.empty()) {
                   out.first = br;
                   out.f_first = s.bodies[2].force.z;
                 }
                 out.all.insert(out.all.end(), br.begin(), br.end());
                 return true;
               });
  out.hash = state_hash(s);
  update_energy(m, s);
  const Energy& en = s.energy;
  out.body_work = en.body_work;
  out.fracture = en.fracture;
  out.balance = en.total() + en.dissipated + en.fracture - en.body_work - E0;
  return out;
}

TEST(BondFailureLattice, first_break_is_bottom_layer_mid_span_at_the_beam_theory_load_and_bit_identical_across_threads) {
  const LatticeRun r1 = bend_lattice(1);
  ASSERT_FALSE(r1.first.empty()) << "no bond broke; raise dz_max";
  ASSERT_GT(r1.all.size(), r1.first.size()) << "the run should go on breaking after the first";
  const double h = kNc * kD, w = kNc * kD, span = kSpan * kD;
  for (const BondBreak& b : r1.first) {
    // Bottom layer: sphere centres at z = -(h - d)/2; mid-span: the bonds next to x = 0.
    EXPECT_NEAR(b.z, -0.5 * (h - kD), 0.1 * kD) << b.id_i << "-" << b.id_j;
    EXPECT_LT(std::fabs(b.x), kD) << b.id_i << "-" << b.id_j;
    EXPECT_EQ(b.mode, Failure::tension);
  }
  // Beam theory: at the bond point x = d/2 the moment is M = F/2 (L/2 - d/2). The bottom row's
  // centres see the fibre stress M (h - d)/2 / I; a bond carries the row's tributary area d^2, so
  // T/A = (d^2/A) M (h - d)/(2 I). The curvature kappa = M/(E I), with the lattice modulus
  // E = kn A/d, turns the bond by kappa d, so |Ms| rb/I_b = kn kappa d rb = (d^2/A) M rb / I.
  // Together sigma_max = (d^2/A) (M/I) ((h - d)/2 + rb).
  const double I = w * h * h * h / 12, F = r1.f_first;
  const double M = 0.5 * F * (0.5 * span - 0.5 * kD);
  const double sigma = kD * kD / kA * M / I * (0.5 * (h - kD) + kRb);
  EXPECT_NEAR(sigma / kSigmaC, 1.0, 0.10) << "F at the first break " << F << " N";
  std::printf("first break: %zu bonds at F = %.4g N, beam theory gives them sigma_max = %.4g "
              "sigma_c; %zu breaks in all, balance error %.2g of the support work\n",
              r1.first.size(), F, sigma / kSigmaC, r1.all.size(), r1.balance / r1.body_work);
  // Energy: what the supports did went into the beam, the damping and the broken springs.
  EXPECT_GT(r1.fracture, 0);
  EXPECT_LT(std::fabs(r1.balance), 1e-3 * r1.body_work);
  // The same breaks, in the same order, and the same final state on 2 threads.
  const LatticeRun r2 = bend_lattice(2);
  EXPECT_EQ(r2.hash, r1.hash);
  ASSERT_EQ(r2.all.size(), r1.all.size());
  for (std::size_t k = 0; k < r1.all.size(); ++k) {
    EXPECT_EQ(r2.all[k].step, r1.all[k].step);
    EXPECT_EQ(r2.all[k].id_i, r1.all[k].id_i);
    EXPECT_EQ(r2.all[k].id_j, r1.all[k].id_j);
  }
}

}  // namespace
}  // namespace flexdem
