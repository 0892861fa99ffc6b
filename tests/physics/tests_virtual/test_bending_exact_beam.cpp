// Exact beam (spec §6): a bonded simple-cubic lattice beam (no Hertz contact engaged between bonded
// spheres) in 3- and 4-point bending gives the lattice modulus E = kn A / l once the Timoshenko
// shear term with G = kt A / (2 l) is accounted for. The quasi-static solver (spec §9) on the same
// beam gives the explicit run's modulus within 0.3 % (issue 13).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "analysis/force_network.hpp"
#include "analysis/line_fit.hpp"
#include "analysis/voigt.hpp"
#include "integrate/time_step.hpp"
#include "scene/bonding.hpp"
#include "scene/lattice.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"
#include "tests_virtual/bending.hpp"
#include "tests_virtual/bending_static.hpp"

namespace flexdem {
namespace {

constexpr double kL = 32e-6, kR = 15e-6, kKn = 1e15, kRatio = 1.16, kRb = 11e-6;
// 135 x 8 x 8 spheres: span 112 l, L/h = 14; 135 = 3 x 45 puts three sphere columns into each
// force-network cell, so the lattice does not alias against the 45 cells.
constexpr int kNx = 135, kNw = 8;

struct Outcome {
  double E_measured, E_apparent_theory, r2, ke_max, E_voigt;
  double E_static;       // the static solver's modulus on the same beam, same fit window
  ForceNetwork network;  // at the final displacement
  double a_m;
};

// Runs the test and returns the Euler–Bernoulli modulus of the fitted slope against the modulus a
// Timoshenko beam of the lattice's E and G would show in the same formula.
// The beam and its supports.
void make_beam(double a_over_L, Model& m, State& s, bending::Spec& spec) {
  m = testing::alumina_model(0.0, 0.9, 0.0, 2e-6);
  testing::bonded_lattice(m, s, {kNx, kNw, kNw}, kL, kR, kKn, kKn / kRatio, kRb, 3e-6);
  spec.span_m = 112 * kL;
  spec.a_m = a_over_L * spec.span_m;
  spec.v_load_m_s = 10e-3;
  spec.v_approach_m_s = 10e-3;
  spec.dz_max_m = 1e-6;
}

// The static solver's modulus of the beam, fitted over the same window (30-100 %).
double bend_static(double a_over_L) {
  Model m;
  State s;
  bending::Spec spec;
  make_beam(a_over_L, m, s, spec);
  bending::add_supports(spec, m, s);
  m.finalize_pairs(0.9, 0.0);
  bending::StaticSpec ss;
  ss.fit_window = {0.3, 1.0};
  bending::Progress pr;
  std::vector<double> dz, f;
  bending::run_static(spec, ss, m, s, pr, [&](const bending::Record& r) {
    if (r.dz_m < 0.3 * spec.dz_max_m * (1 - 1e-9)) return;
    dz.push_back(r.dz_m), f.push_back(r.f_upper_N);
  });
  return bending::modulus_from_slope(spec, fit_line(dz, f).slope, kNw * kL, kNw * kL);
}

Outcome bend(double a_over_L, double damping_per_s) {
  Model m;
  State s;
  bending::Spec spec;
  make_beam(a_over_L, m, s, spec);
  const double E_voigt = voigt_bound(m, s, kNx * kL * kNw * kL * kNw * kL).E_x_Pa;
  bending::add_supports(spec, m, s);
  m.finalize_pairs(0.9, 0.0);
  // Damping removes the beam's ringing; at constant loading speed its force is constant and
  // shifts the force-displacement line without changing its slope.
  // gamma = 1.5e5 1/s is about half the critical value of the beam's first bending mode
  // (period ~40 us), so the start-up transient dies out within about one period.
  m.viscous_damping_per_s = damping_per_s;
  Engine e(m, s);
  m.dt_s = estimate_time_step(m, s, 0.5, 0.01).dt_s;
  std::vector<double> dz, f;
  double ke_max = 0;
  bending::run(spec, m, s, e, 50, [&](const bending::Record& r) {
    if (r.dz_m < 0.3 * spec.dz_max_m) return;  // fit window 30-100 % (spec §5 default)
    dz.push_back(r.dz_m), f.push_back(r.f_upper_N);
    ke_max = std::max(ke_max, r.kinetic_J / r.elastic_J);
  });
  const LineFit fit = fit_line(dz, f);
  const double w = kNw * kL, h = kNw * kL;
  const double E = kKn * std::numbers::pi * kRb * kRb / kL;
  const double G = kKn / kRatio * std::numbers::pi * kRb * kRb / (2 * kL);
  const double I = w * h * h * h / 12, A = w * h, kappa = 5.0 / 6.0, L = spec.span_m;
  const double a = spec.a_m;
  // Load-point compliance of a Timoshenko beam (bending + shear).
  const double compliance = spec.three_point()
                                ? L * L * L / (48 * E * I) + L / (4 * kappa * G * A)
                                : a * a * (3 * L - 4 * a) / (12 * E * I) + a / (2 * kappa * G * A);
  return {bending::modulus_from_slope(spec, fit.slope, w, h),
          bending::modulus_from_slope(spec, 1.0 / compliance, w, h), fit.r2, ke_max, E_voigt,
          bend_static(a_over_L), force_network(m, s, {kNx * kL, w, h}), spec.a_m};
}

// The checks on the modulus shared by the 3- and 4-point runs.
void expect_lattice_modulus(const Outcome& o) {
  EXPECT_GT(o.r2, 0.99);
  std::printf("E/E_theory = %.4f, r2 = %.5f, kinetic/elastic max %.3g\n",
              o.E_measured / o.E_apparent_theory, o.r2, o.ke_max);
  EXPECT_LT(o.E_measured, o.E_voigt);  // the affine bound lies above the measured modulus
  EXPECT_NEAR(o.E_measured / o.E_apparent_theory, 1.0, 0.03)
      << "E = " << o.E_measured << " Pa, Timoshenko lattice " << o.E_apparent_theory
      << " Pa, kinetic/elastic max " << o.ke_max;
  // The static solve is the zero-speed limit of the explicit run (issue 13: within 0.3 %).
  std::printf("E_static/E_explicit = %.5f\n", o.E_static / o.E_measured);
  EXPECT_NEAR(o.E_static / o.E_measured, 1.0, 0.003)
      << "static " << o.E_static << " Pa, explicit " << o.E_measured << " Pa";
}

TEST(BendingExactBeam, three_point_modulus_matches_lattice_theory_with_shear) {
  const Outcome o = bend(0.5, 1.5e5);
  expect_lattice_modulus(o);
}

// One 4-point run (a/L = 0.25) checks both the modulus and the force network.
TEST(BendingExactBeam, four_point_gives_lattice_modulus_and_a_constant_moment_force_network) {
  // Damping near the critical value of the first mode: at half of it the 4-point run's ringing
  // left E 0.35 % above the static limit at 10 mm/s (0.10 % at 3e5 1/s; 0.01 % at 5 mm/s and
  // 0.003 % at 2.5 mm/s with 1.5e5 1/s, docs/static-solver.md), at twice this test's time.
  const Outcome o = bend(0.25, 3e5);
  expect_lattice_modulus(o);

  // Spec §5: in 4-point bending the moment, and so the force network, is constant between the
  // upper supports; the top zone is compressed, the bottom one stretched, about symmetrically.
  const ForceNetwork& fn = o.network;
  const double x_in = 0.5 * 112 * kL - o.a_m;  // upper supports at +-x_in
  std::vector<double> top, bottom;
  for (int ix = 0; ix < fn.nx; ++ix) {
    // Cells wholly between the upper supports, one cell clear of each (their contact spreads).
    const double half = 0.5 * fn.box_m[0] / fn.nx;
    if (std::fabs(fn.x_centre(ix)) + half > x_in - 2 * half) continue;
    top.push_back(fn.at(2, ix)), bottom.push_back(fn.at(0, ix));
  }
  ASSERT_GE(top.size(), 8u);
  double mt = 0, mb = 0;
  for (std::size_t k = 0; k < top.size(); ++k) mt += top[k], mb += bottom[k];
  mt /= static_cast<double>(top.size()), mb /= static_cast<double>(bottom.size());
  EXPECT_GT(mt, 0.0);  // compression on top
  EXPECT_LT(mb, 0.0);  // tension at the bottom
  for (std::size_t k = 0; k < top.size(); ++k) {
    EXPECT_NEAR(top[k], mt, 0.10 * std::fabs(mt)) << "top cell " << k;
    EXPECT_NEAR(bottom[k], mb, 0.10 * std::fabs(mb)) << "bottom cell " << k;
  }
  EXPECT_NEAR(-mb / mt, 1.0, 0.15);
}

}  // namespace
}  // namespace flexdem
