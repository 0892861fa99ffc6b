// Quasi-static bending to fracture (tests_virtual/bending_static.hpp with failure,
// docs/static-fracture.md) of the lattice beam of the explicit failure test
// (tests/physics/step/test_bond_failure.cpp): the first break is in the bottom layer at mid-span,
// in tension, at the load the lattice's own beam theory gives; the same bonds break in the same
// order on 1 and 2 threads; the supports' work is the elastic energy plus the energy released
// at the breaks at every equilibrium, to the accuracy of the trapezoid rule the work is summed
// with.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <numbers>
#include <utility>
#include <vector>

#include "analysis/energy.hpp"
#include "core/parallel.hpp"
#include "integrate/time_step.hpp"
#include "step/engine.hpp"
#include "support/failure_lattice.hpp"
#include "tests_virtual/bending.hpp"
#include "tests_virtual/bending_static.hpp"

namespace flexdem {
namespace {

namespace qs = quasi_static;

using Beam = testing::FailureLattice;  // support/failure_lattice.hpp
constexpr double kD = Beam::kD, kRb = Beam::kRb, kSpan = Beam::kSpan, kSigmaC = Beam::kSigmaC;
constexpr int kNc = Beam::kNc;

struct Point {
  double dz, f, work, elastic, released;
  int events;
  bool snap_back;
};

struct Fracture {
  std::vector<qs::StaticBreak> breaks;
  std::vector<Point> points;
  double f_max = 0;
  std::uint64_t hash = 0;
  bending::StaticStats stats;
};

// `strength`: each bond's sigma_c and tau_c scaled by strength(bond index) (a draw); `path`: the
// elastic path shared with other draws (quasi_static/elastic_path.hpp).
Fracture bend_to_fracture(int threads, int increments = 10, const std::string& linear = "auto",
                          const std::function<double(std::size_t)>& strength = {},
                          std::shared_ptr<qs::ElasticPath> path = nullptr) {
  parallel::ScopedThreads team(threads);
  Beam beam(1.2e-6);
  Model& m = beam.m;
  State& s = beam.s;
  if (strength) {
    auto& t = s.bonds.parallel();
    using L = Bonds::Law;
    for (std::size_t b = 0; b < t.size(); ++b)
      t.col[L::col_sigma_c][b] *= strength(b), t.col[L::col_tau_c][b] *= strength(b);
  }
  bending::StaticSpec ss;
  ss.solve.elastic_path = std::move(path);
  ss.increments = increments;
  ss.fit_window = {0.0, 1.0};
  ss.solve.linear_solver = linear;
  ss.failure = true;
  Fracture out;
  ss.on_breaks = [&](const std::vector<qs::StaticBreak>& b) {
    out.breaks.insert(out.breaks.end(), b.begin(), b.end());
  };
  ss.finished = [&] {  // the force below 30 % of its peak after a break
    return !out.breaks.empty() && out.points.back().f < 0.3 * out.f_max;
  };
  bending::Progress pr;
  out.stats = bending::run_static(beam.spec, ss, m, s, pr, [&](const bending::Record& r) {
    const Energy& e = s.energy;
    out.points.push_back({r.dz_m, r.f_upper_N, e.body_work, e.bond_elastic + e.contact_elastic,
                          e.fracture + e.dissipated, r.point->events,
                          r.point->branch == qs::StaticPoint::snap_back});
    out.f_max = std::max(out.f_max, r.f_upper_N);
  });
  out.hash = state_hash(s);
  return out;
}

TEST(BendingStaticFracture, first_break_is_bottom_layer_mid_span_at_the_lattice_beam_theory_load) {
  const Fracture r = bend_to_fracture(1);
  ASSERT_FALSE(r.breaks.empty()) << "no bond broke; raise dz_max";
  const double h = kNc * kD, span = kSpan * kD;
  std::vector<const qs::StaticBreak*> first;
  for (const qs::StaticBreak& b : r.breaks)
    if (b.at.event == 1) first.push_back(&b);
  for (const qs::StaticBreak* b : first) {
    // Bottom layer: sphere centres at z = -(h - d)/2; mid-span: the bonds next to x = 0.
    EXPECT_NEAR(b->bond.z, -0.5 * (h - kD), 0.1 * kD) << b->bond.id_i << "-" << b->bond.id_j;
    EXPECT_LT(std::fabs(b->bond.x), kD) << b->bond.id_i << "-" << b->bond.id_j;
    EXPECT_EQ(b->bond.mode, laws::BondFailure::tension);
    EXPECT_NEAR(b->ratio, 1.0, 1e-6);
  }
  // Euler–Bernoulli on the lattice itself: a section cuts one bond per lattice column, at
  // height z_b; a curvature kappa stretches it by kappa z_b d and bends it by kappa d, so
  // M = kn kappa d (A sum z_b^2 + N I_b), and the bottom bond's rim stress is
  // sigma_max = kn kappa d ((h - d)/2 + rb) = M ((h - d)/2 + rb) / (A sum z_b^2 + N I_b).
  // At the bond point x = d/2 of 3-point bending, M = F/2 (L/2 - d/2).
  const double A = std::numbers::pi * kRb * kRb, Ib = 0.25 * A * kRb * kRb;
  double sum_z2 = 0;
  for (int iy = 0; iy < kNc; ++iy)
    for (int iz = 0; iz < kNc; ++iz) {
      const double z = (iz - 0.5 * (kNc - 1)) * kD;
      sum_z2 += z * z;
    }
  const double F_theory = kSigmaC * (A * sum_z2 + kNc * kNc * Ib) / (0.5 * (h - kD) + kRb) /
                          (0.5 * (0.5 * span - 0.5 * kD));
  const double F = first.front()->at.force_N;
  std::printf("first break: %zu bonds at F = %.6g N (lattice beam theory %.6g N, %+.3f %%) at "
              "dz = %.5g um; %zu breaks in %d events, %d equilibria\n",
              first.size(), F, F_theory, 100 * (F / F_theory - 1), first.front()->at.level * 1e6,
              r.breaks.size(), r.stats.break_events, r.stats.equilibria);
  EXPECT_NEAR(F / F_theory, 1.0, 0.005);
  // The beam breaks through: the force falls below 30 % of its peak.
  EXPECT_LT(r.points.back().f, 0.3 * r.f_max);
}

TEST(BendingStaticFracture, strength_draws_on_one_specimen_share_the_elastic_path_to_the_bit) {
  // Three draws of the strengths on one beam (a spread of +-10 % about 15 MPa): the second 8 %
  // weaker, the third 30 % stronger. The later draws take the equilibria before their first
  // break from the path. The weaker one, whose elastic path the first one's holds, ends in the
  // state, the breaks and the peak of the same draw run alone, to the bit. The stronger one
  // loads beyond the first's first break and solves the rest of its elastic path itself (and
  // adds it to the path), with a linear solver whose state differs from a run alone: the same
  // bonds break, the peak to the solver's tolerance.
  auto draw = [](double scale, int seed) {
    return [=](std::size_t b) {
      return scale * (1.0 + 0.1 * std::sin(1.7 * static_cast<double>(b) + seed));
    };
  };
  auto path = std::make_shared<qs::ElasticPath>();
  const Fracture first = bend_to_fracture(1, 10, "auto", draw(1.0, 1), path);
  EXPECT_EQ(first.stats.equilibria_reused, 0);
  ASSERT_GT(path->size(), 2u);
  for (auto [scale, seed] : {std::pair{0.92, 2}, std::pair{1.3, 3}}) {
    SCOPED_TRACE(scale);
    const std::size_t kept = path->size();
    const Fracture shared = bend_to_fracture(1, 10, "auto", draw(scale, seed), path);
    const Fracture alone = bend_to_fracture(1, 10, "auto", draw(scale, seed));
    ASSERT_FALSE(alone.breaks.empty());
    EXPECT_GT(shared.stats.equilibria_reused, 0);
    EXPECT_EQ(shared.stats.equilibria + shared.stats.equilibria_reused, alone.stats.equilibria);
    ASSERT_EQ(shared.breaks.size(), alone.breaks.size());
    for (std::size_t k = 0; k < alone.breaks.size(); ++k)
      EXPECT_EQ(shared.breaks[k].bond.bond, alone.breaks[k].bond.bond);
    if (scale < 1) {
      EXPECT_EQ(shared.hash, alone.hash);
      EXPECT_EQ(shared.f_max, alone.f_max);
      EXPECT_EQ(path->size(), kept);
    } else {
      EXPECT_NEAR(shared.f_max, alone.f_max, 1e-6 * alone.f_max);
      EXPECT_GT(path->size(), kept);
    }
  }
}

TEST(BendingStaticFracture, the_same_bonds_break_in_the_same_order_on_one_and_two_threads) {
  const Fracture r1 = bend_to_fracture(1), r2 = bend_to_fracture(2);
  EXPECT_EQ(r1.hash, r2.hash);
  ASSERT_EQ(r1.breaks.size(), r2.breaks.size());
  for (std::size_t k = 0; k < r1.breaks.size(); ++k) {
    EXPECT_EQ(r1.breaks[k].bond.id_i, r2.breaks[k].bond.id_i);
    EXPECT_EQ(r1.breaks[k].bond.id_j, r2.breaks[k].bond.id_j);
    EXPECT_EQ(r1.breaks[k].at.level, r2.breaks[k].at.level);
  }
  EXPECT_EQ(r1.f_max, r2.f_max);
}

TEST(BendingStaticFracture, supports_work_is_elastic_energy_plus_released_energy_at_every_equilibrium) {
  // The work is summed by the trapezoid rule between equilibria, exact for a linear response:
  // the error comes from the support contacts' Hertz law and falls with the increment squared.
  auto worst = [](const Fracture& r) {
    double e = 0;
    for (const Point& p : r.points)
      if (p.work > 0) e = std::max(e, std::fabs(p.work - p.elastic - p.released) / r.points.back().work);
    return e;
  };
  const Fracture coarse = bend_to_fracture(2, 10), fine = bend_to_fracture(2, 20);
  const double ec = worst(coarse), ef = worst(fine);
  std::printf("largest balance error over the support work: %.3g (10 increments), %.3g (20)\n", ec, ef);
  EXPECT_GT(coarse.breaks.size(), 0u);
  EXPECT_LT(ec, 2e-3);
  EXPECT_LT(ef, 0.4 * ec);  // second order: a quarter, with room
  // Energy leaves at each break: the released energy grows with every event.
  double released = 0;
  for (const Point& p : coarse.points) {
    EXPECT_GE(p.released, released);
    released = p.released;
  }
  EXPECT_GT(released, 0);
}

// The symmetric lattice's first event breaks a group of bonds at ratios equal to rounding; their
// order within the event follows the rounding of each method, the group does not.
TEST(BendingStaticFracture, multigrid_method_breaks_the_bonds_of_the_direct_factor_first) {
  const Fracture d = bend_to_fracture(2, 10, "cholesky"), g = bend_to_fracture(2, 10, "cg-gamg");
  auto first_event = [](const Fracture& r) {
    std::vector<std::pair<std::int64_t, std::int64_t>> ids;
    for (const qs::StaticBreak& b : r.breaks)
      if (b.at.event == 1) ids.emplace_back(b.bond.id_i, b.bond.id_j);
    std::sort(ids.begin(), ids.end());
    return ids;
  };
  ASSERT_FALSE(d.breaks.empty());
  ASSERT_FALSE(g.breaks.empty());
  EXPECT_EQ(first_event(d), first_event(g));
  EXPECT_NEAR(g.breaks.front().at.level / d.breaks.front().at.level, 1.0, 1e-5);
  EXPECT_NEAR(g.f_max / d.f_max, 1.0, 1e-4);
}


// The explicit run of the same beam (test_bond_failure.cpp's, damped near the first mode's
// critical rate so that it is quasi-static): its first breaking step breaks the bonds of the
// static run's first event, at a force within 0.5 %.
TEST(BendingStaticFracture, explicit_run_breaks_the_same_bonds_first_at_the_same_load) {
  const Fracture st = bend_to_fracture(2);
  Beam beam(1.0e-6);
  Model& m = beam.m;
  State& s = beam.s;
  const bending::Spec& spec = beam.spec;
  m.viscous_damping_per_s = 1.5e5;
  Engine e(m, s);
  m.dt_s = estimate_time_step(m, s, 0.5, 0.01).dt_s;
  std::vector<BondBreak> first;
  double f_first = 0;
  bending::Progress pr;
  bending::run(spec, m, s, e, 1000, [](const bending::Record&) {}, pr,
               [&](const bending::Progress&) {
                 if (first.empty() && !e.last_breaks().empty()) {
                   first = e.last_breaks();
                   f_first = s.bodies[2].force.z;
                   return false;
                 }
                 return true;
               });
  ASSERT_FALSE(first.empty()) << "the explicit run broke nothing";
  std::vector<std::pair<std::int64_t, std::int64_t>> ex, qs_ids;
  for (const BondBreak& b : first) ex.emplace_back(b.id_i, b.id_j);
  for (const qs::StaticBreak& b : st.breaks)
    if (b.at.event == 1) qs_ids.emplace_back(b.bond.id_i, b.bond.id_j);
  std::sort(ex.begin(), ex.end());
  std::sort(qs_ids.begin(), qs_ids.end());
  EXPECT_EQ(ex, qs_ids);
  const double f_static = st.breaks.front().at.force_N;
  std::printf("first break: explicit F = %.6g N (%zu bonds), static F = %.6g N (%zu bonds)\n",
              f_first, ex.size(), f_static, qs_ids.size());
  EXPECT_NEAR(f_first / f_static, 1.0, 0.005);
}

}  // namespace
}  // namespace flexdem
