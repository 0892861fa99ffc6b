// A second bond law through the generic bond stage (step/bond_stage.hpp): a plain linear spring
// is one header (laws/linear_spring.hpp), and the same loop that drives the parallel bond gives
// its central force k (d - L0) on a chain of particles, bit-identically on 1 and 2 threads, and
// flags it for breaking when its tension reaches its strength.
#include <gtest/gtest.h>

#include <cmath>

#include "core/bond_table.hpp"
#include "core/parallel.hpp"
#include "core/particles.hpp"
#include "laws/linear_spring.hpp"
#include "step/bond_segments.hpp"
#include "step/bond_stage.hpp"
#include "step/gather.hpp"
#include "step/workspace.hpp"

namespace flexdem {
namespace {

using S = laws::LinearSpring;

struct Chain {
  Particles p;
  BondTable<S> b;
  Chain(int n, double spacing, double k, double rest) {
    for (int a = 0; a < n; ++a)
      p.add(a + 1, {spacing * a + 1e-7 * a * a, 1e-7 * (a % 3), 0}, 10e-6, 10e-6, 3980);
    for (int a = 0; a + 1 < n; ++a) {
      BondTable<S>::Row row{};
      row[S::col_k] = k, row[S::col_rest_length] = rest;
      row[S::col_f_c] = INFINITY;
      // Added j-first for odd a: the table turns the ends round (ids ascending).
      if (a % 2) b.add_row(a + 2, a + 1, a + 1, a, row);
      else b.add_row(a + 1, a + 2, a, a + 1, row);
    }
    b.sort_by_ids();
  }
  /// Forces of the stage, summed per particle by the engine's gather.
  void forces() {
    Workspace w;
    w.bond_segments = build_bond_segments(p.size(), b.i, b.j);
    bond_stage(p, b, w.bond_segments, S::Context{}, 1e-9, false);
    gather_pair_loads(p, w);
  }
};

TEST(LinearSpringBond, the_generic_stage_gives_the_central_force_k_times_stretch) {
  const double k = 2e4, rest = 21e-6;
  Chain c(6, 21.5e-6, k, rest);
  c.forces();
  for (std::size_t a = 0; a < c.p.size(); ++a) {
    Vec3 expect{};
    for (std::size_t q = 0; q < c.b.size(); ++q) {
      if (c.b.i[q] != a && c.b.j[q] != a) continue;
      const std::size_t other = c.b.i[q] == a ? c.b.j[q] : c.b.i[q];
      const Vec3 d = c.p.pos(other) - c.p.pos(a);
      // The spring pulls a towards the other end with k (|d| - L0).
      expect += d / norm(d) * (k * (norm(d) - rest));
    }
    EXPECT_NEAR(c.p.fx[a], expect.x, 1e-12 * k * 1e-6) << a;
    EXPECT_NEAR(c.p.fy[a], expect.y, 1e-12 * k * 1e-6) << a;
    EXPECT_EQ(c.p.tx[a], 0.0);  // a central force: no moments
  }
  // The tension is kept as history, and the energy is T^2 / (2 k).
  const Vec3 d0 = c.p.pos(c.b.j[0]) - c.p.pos(c.b.i[0]);
  EXPECT_NEAR(c.b.col[S::col_tension][0], k * (norm(d0) - rest), 1e-9);
  const double T = c.b.col[S::col_tension][0];
  EXPECT_DOUBLE_EQ(S::energy({k, rest}, {T}), 0.5 * T * T / k);
}

TEST(LinearSpringBond, one_and_two_threads_give_the_same_bits) {
  Chain one(3000, 21.3e-6, 1e4, 21e-6), two(3000, 21.3e-6, 1e4, 21e-6);
  {
    parallel::ScopedThreads t(1);
    one.forces();
  }
  {
    parallel::ScopedThreads t(2);
    two.forces();
  }
  for (std::size_t a = 0; a < one.p.size(); ++a) {
    ASSERT_EQ(one.p.fx[a], two.p.fx[a]) << a;
    ASSERT_EQ(one.p.fy[a], two.p.fy[a]) << a;
  }
}

TEST(LinearSpringBond, a_spring_at_its_strength_is_flagged_for_breaking_in_tension) {
  const double k = 1e4, rest = 20e-6;
  Chain c(4, 20.5e-6, k, rest);
  // Tensions k * stretch ~ 5e-3 N; spring 1 gets a strength just below its tension.
  c.b.col[S::col_f_c] = {INFINITY, 4e-3, INFINITY};
  Workspace w;
  w.bond_segments = build_bond_segments(c.p.size(), c.b.i, c.b.j);
  w.bond_pending.assign(c.b.size(), 0);
  w.block_pending.assign(1, 0);
  ASSERT_TRUE(S::failure_possible(c.b));
  bond_stage(c.p, c.b, w.bond_segments, S::Context{}, 1e-9, true,
             {&w.bond_pending, &w.block_pending});
  EXPECT_EQ(w.block_pending[0], 1);
  EXPECT_EQ(w.bond_pending[0], 0);
  EXPECT_EQ(w.bond_pending[1], static_cast<std::uint8_t>(S::Failure::tension));
  EXPECT_EQ(w.bond_pending[2], 0);
  // A broken spring is never flagged again, and carries nothing.
  c.b.intact[1] = 0;
  bond_stage(c.p, c.b, w.bond_segments, S::Context{}, 1e-9, true,
             {&w.bond_pending, &w.block_pending});
  EXPECT_EQ(w.block_pending[0], 0);
}

}  // namespace
}  // namespace flexdem
