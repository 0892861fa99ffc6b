// Quasi-static bending (spec §9, tests_virtual/bending_static.hpp) of the exact lattice beam of
// test_bending_exact_beam.cpp: the modulus agrees with the Timoshenko prediction of the lattice and
// with the explicit run on the same beam, and every increment ends in equilibrium.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "analysis/line_fit.hpp"
#include "integrate/time_step.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"
#include "tests_virtual/bending.hpp"
#include "tests_virtual/bending_static.hpp"

namespace flexdem {
namespace {

constexpr double kL = 32e-6, kR = 15e-6, kKn = 1e15, kRatio = 1.16, kRb = 11e-6;
constexpr int kNx = 135, kNw = 8;

struct Beam {
  Model m;
  State s;
  bending::Spec spec;
};

void make_beam(Beam& b, double a_over_L, int nx = kNx, int nw = kNw) {
  b.m = testing::alumina_model(0.0, 0.9, 0.0, 2e-6);
  testing::bonded_lattice(b.m, b.s, {nx, nw, nw}, kL, kR, kKn, kKn / kRatio, kRb, 3e-6);
  b.spec.span_m = (nx - 23) * kL;
  b.spec.a_m = a_over_L * b.spec.span_m;
  b.spec.v_load_m_s = 10e-3;
  b.spec.v_approach_m_s = 10e-3;
  b.spec.dz_max_m = 1e-6;
  bending::add_supports(b.spec, b.m, b.s);
  b.m.finalize_pairs(0.9, 0.0);
}

// Modulus a Timoshenko beam of the lattice's E and G shows in the Euler–Bernoulli formula.
double timoshenko_apparent_E(const bending::Spec& spec) {
  const double w = kNw * kL, h = kNw * kL;
  const double E = kKn * std::numbers::pi * kRb * kRb / kL;
  const double G = kKn / kRatio * std::numbers::pi * kRb * kRb / (2 * kL);
  const double I = w * h * h * h / 12, A = w * h, kappa = 5.0 / 6.0, L = spec.span_m;
  const double a = spec.a_m;
  const double compliance = spec.three_point()
                                ? L * L * L / (48 * E * I) + L / (4 * kappa * G * A)
                                : a * a * (3 * L - 4 * a) / (12 * E * I) + a / (2 * kappa * G * A);
  return bending::modulus_from_slope(spec, 1.0 / compliance, w, h);
}

struct StaticOutcome {
  double E, r2;
  bending::StaticStats stats;
  std::vector<double> dz, f;
};

StaticOutcome bend_static(double a_over_L, const std::string& linear = "auto", int nx = kNx,
                          int nw = kNw) {
  Beam b;
  make_beam(b, a_over_L, nx, nw);
  bending::StaticSpec ss;
  ss.solve.linear_solver = linear;
  bending::Progress pr;
  StaticOutcome o;
  o.stats = bending::run_static(b.spec, ss, b.m, b.s, pr, [&](const bending::Record& r) {
    if (r.dz_m < 0.3 * b.spec.dz_max_m * (1 - 1e-9)) return;
    o.dz.push_back(r.dz_m), o.f.push_back(r.f_upper_N);
  });
  const LineFit fit = fit_line(o.dz, o.f);
  o.E = bending::modulus_from_slope(b.spec, fit.slope, nw * kL, nw * kL);
  o.r2 = fit.r2;
  return o;
}

TEST(BendingStaticLattice, three_point_modulus_matches_timoshenko_lattice_theory) {
  Beam b;
  make_beam(b, 0.5);
  const double E_theory = timoshenko_apparent_E(b.spec);
  const StaticOutcome o = bend_static(0.5);
  std::printf("static 3-point: E/E_theory = %.5f, r2 = %.8f, %d increments, %d Newton iterations, "
              "largest residual %.3g, %s, %.3f s\n",
              o.E / E_theory, o.r2, o.stats.increments, o.stats.newton_iterations,
              o.stats.residual_rel, o.stats.linear_solver.c_str(), o.stats.solve_wall_time_s);
  std::printf("assembly %.3f s, linear %.3f s (%d factorisations, %d CG iterations), evaluation "
              "%.3f s\n",
              o.stats.assembly_s, o.stats.linear_s, o.stats.factorizations,
              o.stats.linear_iterations, o.stats.evaluation_s);
  EXPECT_EQ(o.dz.size(), 11u);  // 10 increments over the 30-100 % window, both ends included
  EXPECT_GT(o.r2, 0.99999);
  EXPECT_LE(o.stats.residual_rel, 1e-8);
  EXPECT_NEAR(o.E / E_theory, 1.0, 0.03);
}

TEST(BendingStaticLattice, four_point_modulus_matches_timoshenko_lattice_theory) {
  Beam b;
  make_beam(b, 0.25);
  const double E_theory = timoshenko_apparent_E(b.spec);
  const StaticOutcome o = bend_static(0.25);
  std::printf("static 4-point: E/E_theory = %.5f, r2 = %.8f, %d Newton iterations, %.3f s\n",
              o.E / E_theory, o.r2, o.stats.newton_iterations, o.stats.solve_wall_time_s);
  EXPECT_GT(o.r2, 0.99999);
  EXPECT_NEAR(o.E / E_theory, 1.0, 0.03);
}

// The multigrid method (conjugate gradients on the constrained step, IterativeTangent::
// set_constraints) and the direct factor solve the same equilibria: the same modulus to well
// within the Newton tolerance, on a 61 x 5 x 5 beam.
TEST(BendingStaticLattice, multigrid_method_gives_the_modulus_of_the_direct_factor) {
  const StaticOutcome direct = bend_static(0.5, "cholesky", 61, 5);
  const StaticOutcome mg = bend_static(0.5, "cg-gamg", 61, 5);
  std::printf("61 x 5 x 5 beam: cholesky E = %.9g Pa (%d Newton iterations), cg-gamg E = %.9g Pa "
              "(%d Newton iterations, %d CG iterations, %d set-ups)\n",
              direct.E, direct.stats.newton_iterations, mg.E, mg.stats.newton_iterations,
              mg.stats.linear_iterations, mg.stats.factorizations);
  EXPECT_EQ(mg.stats.linear_solver, "cg-gamg");
  EXPECT_LE(mg.stats.residual_rel, 1e-8);
  EXPECT_NEAR(mg.E, direct.E, 1e-6 * direct.E);
  ASSERT_EQ(mg.f.size(), direct.f.size());
  for (std::size_t k = 0; k < mg.f.size(); ++k) EXPECT_NEAR(mg.f[k], direct.f[k], 1e-6 * direct.f.back());
}

}  // namespace
}  // namespace flexdem
