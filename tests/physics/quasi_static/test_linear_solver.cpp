// The factored tangent with low-rank support updates (quasi_static/linear_solver.hpp): a factor
// made with other support contacts, updated by the Woodbury identity to the current ones (a
// stiffer contact, a contact that was not there, one that is gone), solves the current tangent
// as a factor made from it does.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "quasi_static/linear_solver.hpp"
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

TEST(QuasiStaticLinearSolver, support_update_of_an_old_factor_solves_the_current_tangent) {
  // A bonded 21 x 3 x 3 lattice beam with its three supports pressed 40 nm into it.
  Model m = testing::alumina_model(0.0);
  State s;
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
  qs::Evaluation now;
  sys.evaluate(std::vector<double>(6 * n, 0.0), true, now);
  ASSERT_GE(now.springs.size(), 6u);  // three particles across the width at each support

  // The factor's contacts: the first softer, the second not yet touching, and one more that
  // has since opened.
  qs::Evaluation then = now;
  const qs::SupportSpring a = now.springs[0], b = now.springs[1];
  add_spring(then, a.i, -0.7 * a.k, a.n);
  then.springs[0].k = 0.3 * a.k;
  add_spring(then, b.i, -b.k, b.n);
  then.springs.erase(then.springs.begin() + 1);
  const double up[3] = {0.0, 0.0, 1.0};
  const std::uint32_t gone = static_cast<std::uint32_t>(n / 2);
  add_spring(then, gone, a.k, up);
  then.springs.push_back(qs::SupportSpring{gone, 0, a.k, {0.0, 0.0, 1.0}});

  std::vector<double> ground(6 * n);
  for (std::size_t k = 0; k < ground.size(); ++k) ground[k] = (k % 6) < 3 ? 10.0 : 1e-9;
  std::vector<double> px(s.particles.x.begin(), s.particles.x.end()),
      py(s.particles.y.begin(), s.particles.y.end()), pz(s.particles.z.begin(), s.particles.z.end());
  const qs::Layout layout = qs::slab_layout(px);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> rhs(6 * n);
  for (std::size_t k = 0; k < rhs.size(); ++k) rhs[k] = (k % 6) < 3 ? 1e-3 * u(rng) : 1e-8 * u(rng);

  qs::LinearSolver updated(layout, "cholesky", px, py, pz, 1e-10);
  updated.factor(then, ground);
  updated.update_supports(now);
  std::vector<double> x_updated;
  updated.apply(rhs, x_updated);
  // Substitutions (passes over the factor): one at the factor for the columns of every contact
  // touching then, one for the contact that was not there, one for the right-hand side.
  EXPECT_EQ(updated.substitutions(), 1 + 1 + 1);

  qs::LinearSolver fresh(layout, "cholesky", px, py, pz, 1e-10);
  fresh.factor(now, ground);
  fresh.update_supports(now);  // nothing to update: the factor's contacts are the current ones
  std::vector<double> x_fresh;
  fresh.apply(rhs, x_fresh);
  EXPECT_EQ(fresh.substitutions(), 1 + 1);  // the factor's columns, the right-hand side

  double diff = 0, norm = 0;
  for (std::size_t k = 0; k < x_fresh.size(); ++k) {
    const double w = (k % 6) < 3 ? 1.0 : 15e-6;  // rotations as displacements at the surface
    diff += (x_updated[k] - x_fresh[k]) * (x_updated[k] - x_fresh[k]) * w * w;
    norm += x_fresh[k] * x_fresh[k] * w * w;
  }
  ASSERT_GT(norm, 0.0);
  EXPECT_LT(std::sqrt(diff / norm), 1e-9);
  // And the old factor alone, without the update, is 10^4 times further off than that: the
  // update is what does it. (The random load is mostly taken up by the rigid modes the ground
  // stiffness holds, which the supports do not change.)
  std::vector<double> x_old;
  qs::LinearSolver stale(layout, "cholesky", px, py, pz, 1e-10);
  stale.factor(then, ground);
  stale.apply(rhs, x_old);
  double off = 0;
  for (std::size_t k = 0; k < x_fresh.size(); ++k) {
    const double w = (k % 6) < 3 ? 1.0 : 15e-6;
    off += (x_old[k] - x_fresh[k]) * (x_old[k] - x_fresh[k]) * w * w;
  }
  EXPECT_GT(std::sqrt(off / norm), 1e-5);
}

}  // namespace
}  // namespace flexdem
