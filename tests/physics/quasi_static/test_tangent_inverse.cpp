// The two tangent inverses (quasi_static/tangent_inverse.hpp). The factored tangent with
// low-rank support updates (factored_tangent.hpp, support_update.hpp): a factor made with other
// support contacts, updated by the Woodbury identity to the current ones (a stiffer contact, a
// contact that was not there, one that is gone), solves the current tangent as a factor made
// from it does; and a kept multigrid hierarchy (iterative_tangent.hpp), updated the same way,
// preconditions the current tangent as well as a fresh set-up. The matrix-free product
// (pair_operator.hpp) and the assembled factor are the sum of the laws' blocks.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "core/parallel.hpp"
#include "quasi_static/factored_tangent.hpp"
#include "quasi_static/iterative_tangent.hpp"
#include "quasi_static/layout.hpp"
#include "quasi_static/system.hpp"
#include "support/scenes.hpp"
#include "tests_virtual/bending.hpp"

namespace flexdem {
namespace {

namespace qs = quasi_static;

// Adds k n n^T (k may be negative) to the translations of particle i's support block.
void add_spring(qs::Evaluation& ev, std::uint32_t i, double k, const double (&n)[3]) {
  qs::SelfBlock* b = nullptr;
  for (qs::SelfBlock& sb : ev.selves)
    if (sb.i == i) b = &sb;
  if (!b) {
    b = &ev.selves.emplace_back();
    b->i = i;
    for (auto& row : b->K)
      for (double& v : row) v = 0.0;
  }
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) b->K[r][c] += k * n[r] * n[c];
}

// A bonded 21 x 3 x 3 lattice beam with its three supports pressed 40 nm into it: the tangent
// now, and that of an earlier state whose support contacts differ (the first softer, the second
// not yet touching, and one more that has since opened).
struct SupportScene {
  Model m = testing::alumina_model(0.0);
  State s;
  qs::Evaluation now, then;
  std::vector<double> ground, px, py, pz, rhs;
  qs::Layout layout;
  SupportScene();
};

SupportScene::SupportScene() {
  testing::bonded_lattice(m, s, {21, 3, 3}, 32e-6, 15e-6, 1e15, 1e15 / 1.16, 11e-6, 3e-6);
  bending::Spec spec;
  spec.span_m = 18 * 32e-6;
  spec.a_m = 0.5 * spec.span_m;
  bending::add_supports(spec, m, s);
  m.finalize_pairs(0.9, 0.0);
  for (std::size_t k = 0; k < s.bodies.size(); ++k)
    s.bodies[k].position.z += (k < 2 ? 1.0 : -1.0) * (spec.approach_gap_m + 40e-9);
  const qs::System sys(m, s, qs::SystemOptions{});
  const std::size_t n = s.particles.size();
  sys.evaluate(std::vector<double>(6 * n, 0.0), true, now);
  then = now;
  const qs::SupportSpring a = now.springs[0], b = now.springs[1];
  add_spring(then, a.i, -0.7 * a.k, a.n);
  then.springs[0].k = 0.3 * a.k;
  add_spring(then, b.i, -b.k, b.n);
  then.springs.erase(then.springs.begin() + 1);
  const double up[3] = {0.0, 0.0, 1.0};
  const std::uint32_t gone = static_cast<std::uint32_t>(n / 2);
  add_spring(then, gone, a.k, up);
  then.springs.push_back(qs::SupportSpring{gone, 0, a.k, {0.0, 0.0, 1.0}});
  ground.resize(6 * n);
  for (std::size_t k = 0; k < ground.size(); ++k) ground[k] = (k % 6) < 3 ? 10.0 : 1e-9;
  px.assign(s.particles.x.begin(), s.particles.x.end());
  py.assign(s.particles.y.begin(), s.particles.y.end());
  pz.assign(s.particles.z.begin(), s.particles.z.end());
  layout = qs::slab_layout(px);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  rhs.resize(6 * n);
  for (std::size_t k = 0; k < rhs.size(); ++k) rhs[k] = (k % 6) < 3 ? 1e-3 * u(rng) : 1e-8 * u(rng);
}

/// The relative distance of two solutions, rotations weighed as displacements at the surface.
double relative_distance(const std::vector<double>& x, const std::vector<double>& ref) {
  double diff = 0, norm = 0;
  for (std::size_t k = 0; k < ref.size(); ++k) {
    const double w = (k % 6) < 3 ? 1.0 : 15e-6;
    diff += (x[k] - ref[k]) * (x[k] - ref[k]) * w * w;
    norm += ref[k] * ref[k] * w * w;
  }
  return std::sqrt(diff / norm);
}

TEST(QuasiStaticTangentInverse, support_update_of_a_kept_multigrid_hierarchy_preconditions_like_a_fresh_one) {
  const SupportScene sc;
  ASSERT_GE(sc.now.springs.size(), 6u);
  // The hierarchy set up on the earlier tangent, then kept for the current one: the supports'
  // contacts since are taken in by the Woodbury update of the preconditioner.
  qs::IterativeTangent kept(sc.layout, "cg-gamg", sc.px, sc.py, sc.pz, 1e-10, 15e-6);
  kept.assemble(sc.then, sc.ground);
  std::vector<double> x;
  const qs::LinearStats first = kept.solve(sc.rhs, x);
  EXPECT_TRUE(first.refactored);
  kept.assemble(sc.now, sc.ground);
  std::vector<double> x_kept;
  const qs::LinearStats st = kept.solve(sc.rhs, x_kept);
  EXPECT_FALSE(st.refactored) << "the kept hierarchy was set up afresh";

  qs::IterativeTangent fresh(sc.layout, "cg-gamg", sc.px, sc.py, sc.pz, 1e-10, 15e-6);
  fresh.assemble(sc.now, sc.ground);
  std::vector<double> x_fresh;
  const qs::LinearStats fs = fresh.solve(sc.rhs, x_fresh);
  EXPECT_LT(relative_distance(x_kept, x_fresh), 1e-6);
  // As many iterations as the fresh set-up, within one (the bonds did not change, only the
  // supports): 27 and 27 here, where the kept hierarchy without the update took 31.
  EXPECT_LE(st.iterations, fs.iterations + 1) << "fresh " << fs.iterations;
}

// CG's operator is a product over the pair points, without a matrix (pair_operator.hpp);
// the factor's is the assembled SBAIJ matrix. Both must be the sum of the laws' blocks, the
// support blocks and the ground stiffness, applied to x.
TEST(QuasiStaticTangentInverse, matrix_free_product_and_assembled_matrix_are_the_sum_of_the_blocks) {
  const SupportScene sc;
  const std::size_t n = sc.s.particles.size();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> x(6 * n);
  for (std::size_t k = 0; k < x.size(); ++k) x[k] = (k % 6) < 3 ? 1e-9 * u(rng) : 1e-4 * u(rng);
  std::vector<double> ref(6 * n, 0.0);
  for (const qs::PairTangent& p : sc.now.pairs) {
    double K[12][12];
    p.block(K);
    const std::size_t at[2] = {6 * std::size_t{p.i}, 6 * std::size_t{p.j}};
    for (int r = 0; r < 12; ++r)
      for (int c = 0; c < 12; ++c) ref[at[r / 6] + r % 6] += K[r][c] * x[at[c / 6] + c % 6];
  }
  for (const qs::SelfBlock& b : sc.now.selves)
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) ref[6 * b.i + r] += b.K[r][c] * x[6 * b.i + c];
  for (std::size_t k = 0; k < ref.size(); ++k) ref[k] += sc.ground[k] * x[k];
  // Forces and moments each against the largest of their kind.
  double fmax = 0, mmax = 0;
  for (std::size_t k = 0; k < ref.size(); ++k)
    ((k % 6) < 3 ? fmax : mmax) = std::max((k % 6) < 3 ? fmax : mmax, std::fabs(ref[k]));
  ASSERT_GT(fmax, 0.0);
  ASSERT_GT(mmax, 0.0);
  auto check = [&](const std::vector<double>& y, const char* method) {
    ASSERT_EQ(y.size(), ref.size());
    for (std::size_t k = 0; k < ref.size(); ++k)
      ASSERT_NEAR(y[k], ref[k], 1e-12 * ((k % 6) < 3 ? fmax : mmax)) << method << " entry " << k;
  };
  std::vector<double> y;
  qs::IterativeTangent it(sc.layout, "cg-gamg", sc.px, sc.py, sc.pz, 1e-10, 15e-6);
  it.assemble(sc.now, sc.ground);
  it.multiply(x, y);
  check(y, "cg-gamg");
  qs::FactoredTangent ft(sc.layout, 1e-10, 15e-6);
  ft.factor(sc.now, sc.ground);
  ft.multiply(x, y);
  check(y, "cholesky");
}

// A bonded 70 x 8 x 8 lattice beam (4,480 particles, 26,880 unknowns: two row blocks of the
// product, and a finest prolongator large enough to run on the thread team) at a trial point off
// the lattice, so that the normals and springs differ from pair to pair, with a ground stiffness
// of its own per unknown, so that the diagonal part of every block counts.
struct LatticeScene {
  Model m = testing::alumina_model(0.0);
  State s;
  qs::Evaluation ev;
  std::vector<double> ground, px, py, pz, x;
  qs::Layout layout;
  LatticeScene() {
    testing::bonded_lattice(m, s, {70, 8, 8}, 32e-6, 15e-6, 1e15, 1e15 / 1.16, 11e-6, 3e-6);
    m.finalize_pairs(0.9, 0.0);
    const std::size_t n = s.particles.size();
    const qs::System sys(m, s, qs::SystemOptions{});
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<double> q(6 * n);
    x.resize(6 * n);
    for (std::size_t k = 0; k < q.size(); ++k) q[k] = (k % 6) < 3 ? 2e-8 * u(rng) : 1e-4 * u(rng);
    for (std::size_t k = 0; k < x.size(); ++k) x[k] = (k % 6) < 3 ? 1e-9 * u(rng) : 1e-4 * u(rng);
    sys.evaluate(q, true, ev);
    ground.resize(6 * n);
    for (std::size_t k = 0; k < ground.size(); ++k)
      ground[k] = ((k % 6) < 3 ? 1e3 : 1e-7) * (1.5 + u(rng));
    px.assign(s.particles.x.begin(), s.particles.x.end());
    py.assign(s.particles.y.begin(), s.particles.y.end());
    pz.assign(s.particles.z.begin(), s.particles.z.end());
    layout = qs::slab_layout(px);
  }
};

// The product runs over the thread team in blocks of rows (pair_operator.hpp); each row must
// get its terms in the pairs' order whatever the team size, so that a run has the same bits on
// any number of threads. The lattice scene has pairs across the face of its two row blocks.
// Support blocks (the product keeps them apart from the ground's diagonal) on particles spread
// over both blocks, two of them on one particle, the first and the last particle included.
TEST(QuasiStaticTangentInverse, matrix_free_product_has_the_same_bits_on_any_number_of_threads) {
  const LatticeScene sc;
  const std::size_t n = sc.s.particles.size();
  qs::Evaluation ev = sc.ev;
  {
    std::mt19937_64 rng(17);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (std::uint32_t a : {std::uint32_t{0}, std::uint32_t(n / 3), std::uint32_t(n / 3),
                            std::uint32_t(n / 2 + 7), std::uint32_t(n - 1)}) {
      qs::SelfBlock b{a, {}};
      for (int r = 0; r < 6; ++r)
        for (int c = 0; c < 6; ++c) b.K[r][c] = (r < 3 && c < 3 ? 1e6 : 1e-6) * u(rng);
      ev.selves.push_back(b);
    }
  }
  const std::vector<double>&ground = sc.ground, &x = sc.x;
  qs::IterativeTangent ls(sc.layout, "cg-gamg", sc.px, sc.py, sc.pz, 1e-10, 15e-6);
  ls.assemble(ev, ground);
  std::vector<std::vector<double>> y(3);
  for (int t = 1; t <= 3; ++t) {
    parallel::ScopedThreads team(t);
    ls.multiply(x, y[t - 1]);
  }
  // The product is the sum of the blocks (as above), and the same bits on 1, 2 and 3 threads.
  std::vector<double> ref(6 * n, 0.0);
  for (const qs::PairTangent& p : ev.pairs) {
    double K[12][12];
    p.block(K);
    const std::size_t at[2] = {6 * std::size_t{p.i}, 6 * std::size_t{p.j}};
    for (int r = 0; r < 12; ++r)
      for (int c = 0; c < 12; ++c) ref[at[r / 6] + r % 6] += K[r][c] * x[at[c / 6] + c % 6];
  }
  for (const qs::SelfBlock& b : ev.selves)
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) ref[6 * b.i + r] += b.K[r][c] * x[6 * b.i + c];
  for (std::size_t k = 0; k < ref.size(); ++k) ref[k] += ground[k] * x[k];
  double fmax = 0, mmax = 0;
  for (std::size_t k = 0; k < ref.size(); ++k)
    ((k % 6) < 3 ? fmax : mmax) = std::max((k % 6) < 3 ? fmax : mmax, std::fabs(ref[k]));
  ASSERT_GT(fmax, 0.0);
  for (std::size_t k = 0; k < ref.size(); ++k) {
    ASSERT_NEAR(y[0][k], ref[k], 1e-12 * ((k % 6) < 3 ? fmax : mmax)) << "entry " << k;
    ASSERT_EQ(y[1][k], y[0][k]) << "entry " << k << " on 2 threads";
    ASSERT_EQ(y[2][k], y[0][k]) << "entry " << k << " on 3 threads";
  }
}

// A whole solve (the multigrid set-up, its grid transfers on the thread team, CG) has the same
// bits on 1, 2 and 3 threads.
TEST(QuasiStaticTangentInverse, multigrid_solve_has_the_same_bits_on_any_number_of_threads) {
  const LatticeScene sc;
  std::vector<std::vector<double>> dq(3);
  for (int t = 1; t <= 3; ++t) {
    parallel::ScopedThreads team(t);
    qs::IterativeTangent ls(sc.layout, "cg-gamg", sc.px, sc.py, sc.pz, 1e-10, 15e-6);
    ls.assemble(sc.ev, sc.ground);
    ls.solve(sc.x, dq[static_cast<std::size_t>(t - 1)]);
  }
  double big = 0;
  for (double v : dq[0]) big = std::max(big, std::fabs(v));
  ASSERT_GT(big, 0.0);
  EXPECT_EQ(dq[1], dq[0]) << "2 threads against 1";
  EXPECT_EQ(dq[2], dq[0]) << "3 threads against 1";
}

// A kept hierarchy that preconditions a changed tangent of the same pattern badly is set up
// again on it, and the step must be that of a fresh solver. (With GAMG's reuse of its
// prolongators, PETSc 3.18's default, the set-up kept the old smoothed aggregation's eigenvalue
// estimates too, and the Chebyshev smoothers of the thousand times stiffer tangent made the
// preconditioner indefinite: the solve failed after 2 iterations. And the levels must then hold
// the prolongators as GAMG made them: threaded_prolongator.hpp, unthread_prolongators.)
TEST(QuasiStaticTangentInverse, a_set_up_again_on_the_same_pattern_gives_the_step_of_a_fresh_solver) {
  const LatticeScene sc;
  qs::Evaluation stiff = sc.ev;
  const std::size_t n = sc.s.particles.size();
  for (qs::PairTangent& p : stiff.pairs)
    if (sc.px[p.i] < sc.px[0] + 0.5 * (sc.px[n - 1] - sc.px[0])) {
      laws::PairSprings& k = p.point.k;
      k.normal *= 1e3, k.shear *= 1e3, k.twist *= 1e3, k.bend *= 1e3;
    }
  qs::IterativeTangent ls(sc.layout, "cg-gamg", sc.px, sc.py, sc.pz, 1e-10, 15e-6);
  std::vector<double> x0, x1;
  ls.assemble(sc.ev, sc.ground);
  ASSERT_TRUE(ls.solve(sc.x, x0).refactored);
  bool again = false;
  for (int k = 0; k < 3 && !again; ++k) {
    ls.assemble(stiff, sc.ground);
    again = ls.solve(sc.x, x1).refactored;
  }
  ASSERT_TRUE(again) << "no set-up for a tangent the kept hierarchy preconditions badly";
  qs::IterativeTangent fresh(sc.layout, "cg-gamg", sc.px, sc.py, sc.pz, 1e-10, 15e-6);
  fresh.assemble(stiff, sc.ground);
  std::vector<double> x_fresh;
  fresh.solve(sc.x, x_fresh);
  EXPECT_LT(relative_distance(x1, x_fresh), 1e-6);
  EXPECT_GT(relative_distance(x0, x_fresh), 1e-2) << "the stiffening changed nothing";
}

// A new pattern (a contact candidate appears between increments) after a set-up. The factor's
// method factors the new pattern; the iterative methods keep their hierarchy (the set-up's
// pattern, with its own slots for the finest level) until a set-up is due, and then make P and
// the hierarchy anew for the current pattern, letting go of the old ones (renew_P). Every step
// must be that of a solver that never saw the old pattern.
TEST(QuasiStaticTangentInverse, a_new_pattern_after_a_set_up_gives_the_step_of_a_fresh_solver) {
  const SupportScene sc;
  qs::Evaluation wider = sc.now;
  // An open candidate contact between the first and the last particle: a new block in the
  // pattern whose springs are zero, so the tangent itself is unchanged.
  wider.pairs.push_back(qs::PairTangent{0, static_cast<std::uint32_t>(sc.s.particles.size() - 1),
                                        laws::PairPoint{}});
  // The same pattern with the bonds of one half of the beam a thousand times stiffer: a tangent
  // the kept hierarchy preconditions badly, so that a set-up becomes due.
  qs::Evaluation stiff = wider;
  const std::size_t n = sc.s.particles.size();
  for (qs::PairTangent& p : stiff.pairs)
    if (sc.px[p.i] < sc.px[0] + 0.5 * (sc.px[n - 1] - sc.px[0])) {
      laws::PairSprings& k = p.point.k;
      k.normal *= 1e3, k.shear *= 1e3, k.twist *= 1e3, k.bend *= 1e3;
    }
  {
    // The factor's method factors the new pattern.
    qs::FactoredTangent ls(sc.layout, 1e-10, 15e-6);
    std::vector<double> x0, x1, x_fresh;
    ls.factor(sc.then, sc.ground);
    ls.update_supports(sc.then);
    ls.apply(sc.rhs, x0);
    ls.factor(wider, sc.ground);
    ls.update_supports(wider);
    ls.apply(sc.rhs, x1);
    qs::FactoredTangent fresh(sc.layout, 1e-10, 15e-6);
    fresh.factor(sc.now, sc.ground);
    fresh.update_supports(sc.now);
    fresh.apply(sc.rhs, x_fresh);
    EXPECT_LT(relative_distance(x1, x_fresh), 1e-6) << "cholesky";
    EXPECT_GT(relative_distance(x0, x_fresh), 1e-4) << "cholesky: the two tangents differ";
  }
  {
    const char* method = "cg-gamg";
    qs::IterativeTangent ls(sc.layout, method, sc.px, sc.py, sc.pz, 1e-10, 15e-6);
    std::vector<double> x0, x1, x_fresh;
    ls.assemble(sc.then, sc.ground);
    ls.solve(sc.rhs, x0);
    ls.assemble(wider, sc.ground);
    const qs::LinearStats st = ls.solve(sc.rhs, x1);
    EXPECT_FALSE(st.refactored) << method << ": the kept hierarchy was set up for a new pattern";
    qs::IterativeTangent fresh(sc.layout, method, sc.px, sc.py, sc.pz, 1e-10, 15e-6);
    fresh.assemble(sc.now, sc.ground);
    fresh.solve(sc.rhs, x_fresh);
    EXPECT_LT(relative_distance(x1, x_fresh), 1e-6) << method;
    EXPECT_GT(relative_distance(x0, x_fresh), 1e-4) << method << ": the two tangents differ";
    // The stiffened tangent: solved with the kept hierarchy until a set-up is due, then with
    // one made anew for the new pattern.
    bool renewed = false;
    std::vector<double> x2;
    for (int k = 0; k < 3 && !renewed; ++k) {
      ls.assemble(stiff, sc.ground);
      renewed = ls.solve(sc.rhs, x2).refactored;
    }
    EXPECT_TRUE(renewed) << "no set-up for a tangent the kept hierarchy preconditions badly";
    qs::IterativeTangent fresh_stiff(sc.layout, method, sc.px, sc.py, sc.pz, 1e-10, 15e-6);
    fresh_stiff.assemble(stiff, sc.ground);
    std::vector<double> x_stiff;
    fresh_stiff.solve(sc.rhs, x_stiff);
    EXPECT_LT(relative_distance(x2, x_stiff), 1e-6);
    EXPECT_GT(relative_distance(x_stiff, x_fresh), 1e-2) << "the stiffening changed nothing";
  }
}

TEST(QuasiStaticTangentInverse, support_update_of_an_old_factor_solves_the_current_tangent) {
  const SupportScene sc;
  ASSERT_GE(sc.now.springs.size(), 6u);  // three particles across the width at each support

  qs::FactoredTangent updated(sc.layout, 1e-10, 1.0);
  updated.factor(sc.then, sc.ground);
  updated.update_supports(sc.now);
  std::vector<double> x_updated;
  updated.apply(sc.rhs, x_updated);
  // Substitutions (passes over the factor): one at the factor for the columns of every contact
  // touching then, one for the contact that was not there, one for the right-hand side.
  EXPECT_EQ(updated.substitutions(), 1 + 1 + 1);

  qs::FactoredTangent fresh(sc.layout, 1e-10, 1.0);
  fresh.factor(sc.now, sc.ground);
  fresh.update_supports(sc.now);  // nothing to update: the factor's contacts are the current ones
  std::vector<double> x_fresh;
  fresh.apply(sc.rhs, x_fresh);
  EXPECT_EQ(fresh.substitutions(), 1 + 1);  // the factor's columns, the right-hand side
  EXPECT_LT(relative_distance(x_updated, x_fresh), 1e-9);
  // And the old factor alone, without the update, is 10^4 times further off than that: the
  // update is what does it. (The random load is mostly taken up by the rigid modes the ground
  // stiffness holds, which the supports do not change.)
  std::vector<double> x_old;
  qs::FactoredTangent stale(sc.layout, 1e-10, 1.0);
  stale.factor(sc.then, sc.ground);
  stale.apply(sc.rhs, x_old);
  EXPECT_GT(relative_distance(x_old, x_fresh), 1e-5);
}

}  // namespace
}  // namespace flexdem
