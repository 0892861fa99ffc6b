// Determinism (ARCHITECTURE.md "Determinism"): a small bonded random packing with frictional
// contacts (mu = 0.5, e = 0.9) squeezed by a moving plane gives a bit-identical state
//  - for 1 and 2 OpenMP threads,
//  - for two runs of the same setup,
//  - for two Verlet skins, i.e. different candidate lists and rebuild histories: per-particle
//    sums are ordered by partner id, and candidates out of contact contribute exact zeros.
// The hash itself is checked to be sensitive: a one-ulp change of one initial velocity changes it.
#include <gtest/gtest.h>
#include "core/parallel.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "analysis/energy.hpp"
#include "integrate/time_step.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

constexpr int kN = 450;
constexpr double kBox = 220e-6;
constexpr double kRmin = 10e-6, kRmax = 15e-6, kBondGap = 6e-6;
constexpr double kKn = 1e14, kKt = kKn / 1.16, kRb = 6e-6;
constexpr std::int64_t kSteps = 2000;

struct Packing {
  Model m;
  State s;
};

/// Random non-overlapping spheres; pairs closer than kBondGap (surface to surface) are bonded
/// with probability 0.7, so some near pairs stay unbonded and meet through contacts. A fixed
/// bottom plane and a top plane moving down at 2 m/s (about 12 µm in the run) squeeze the packing;
/// every particle starts with a random velocity and spin.
Packing build(double skin, double dt, bool perturb = false) {
  Packing u{testing::alumina_model(dt, 0.9, 0.5, skin), State{}};
  Model& m = u.m;
  State& s = u.s;
  std::mt19937_64 rng(777);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> g01(0.0, 1.0);
  std::vector<Vec3> pos;
  std::vector<double> rad;
  while (static_cast<int>(pos.size()) < kN) {
    const double r = kRmin + (kRmax - kRmin) * u01(rng);
    const Vec3 c{r + (kBox - 2 * r) * u01(rng), r + (kBox - 2 * r) * u01(rng),
                 r + (kBox - 2 * r) * u01(rng)};
    bool free = true;
    for (std::size_t k = 0; k < pos.size() && free; ++k) free = norm(c - pos[k]) > r + rad[k];
    if (free) pos.push_back(c), rad.push_back(r);
  }
  // Storage order differs from id order: ids are a scrambled sequence.
  double ztop = 0;
  for (int k = 0; k < kN; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const std::size_t a = s.particles.add((k * 7919) % 100003, pos[kk], rad[kk], rad[kk], 3980);
    s.particles.set_vel(a, Vec3{g01(rng), g01(rng), g01(rng)} * 0.5);
    s.particles.set_omega(a, Vec3{g01(rng), g01(rng), g01(rng)} * 2e4);
    ztop = std::max(ztop, pos[kk].z + rad[kk]);
  }
  if (perturb) s.particles.vx[17] = std::nextafter(s.particles.vx[17], 1.0);
  for (std::uint32_t a = 0; a < static_cast<std::uint32_t>(kN); ++a)
    for (std::uint32_t b = a + 1; b < static_cast<std::uint32_t>(kN); ++b) {
      const double gap = norm(pos[b] - pos[a]) - rad[a] - rad[b];
      if (gap < kBondGap && u01(rng) < 0.7) testing::bond(m, s, a, b, kKn, kKt, kRb);
    }
  s.bonds.parallel().sort_by_ids();
  BodyShape bottom{.name = "bottom", .kind = BodyKind::plane, .normal = {0, 0, 1}};
  BodyShape top{.name = "top", .kind = BodyKind::plane, .normal = {0, 0, -1}};
  bottom.restitution = top.restitution = 0.9;
  m.bodies = {bottom, top};
  BodyState bb, bt;
  bb.position = {0, 0, 0};
  bt.position = {0, 0, ztop - 0.2e-6};
  bt.velocity = {0, 0, -2.0};
  s.bodies = {bb, bt};
  m.finalize_pairs(0.9, 0.5);
  return u;
}

struct Outcome {
  std::uint64_t hash = 0;
  std::int64_t builds = 0;
  std::size_t candidates = 0, sliding_history = 0;
  double top_force = 0;
};

Outcome run_packing(int threads, double skin, double dt, bool perturb = false) {
  const int saved = parallel::threads();
  parallel::set_threads(threads);
  Packing u = build(skin, dt, perturb);
  Engine e(u.m, u.s);
  std::size_t max_candidates = 0;
  e.run(kSteps,
        [&](const State& st) { max_candidates = std::max(max_candidates, st.contacts.size()); });
  parallel::set_threads(saved);
  Outcome o;
  o.hash = state_hash(u.s);
  o.builds = u.s.contacts.builds;
  o.candidates = max_candidates;
  for (std::size_t k = 0; k < u.s.contacts.size(); ++k)
    if (u.s.contacts.dtx[k] != 0 || u.s.contacts.dty[k] != 0 || u.s.contacts.dtz[k] != 0)
      ++o.sliding_history;
  o.top_force = u.s.bodies[1].force.z;
  return o;
}

TEST(Determinism, state_is_bit_identical_across_threads_repeats_and_neighbour_skins) {
  // One time step for every run (the estimate depends on the candidate list, hence on the skin).
  Packing probe = build(2e-6, 1e-12);
  ASSERT_GT(probe.s.bonds.size(), 2 * 256u);  // several bond blocks for the threads to share
  {
    Engine e(probe.m, probe.s);
    const TimeStepEstimate est = estimate_time_step(probe.m, probe.s, 0.3, 1e-3);
    ASSERT_TRUE(std::isfinite(est.dt_s));
    probe.m.dt_s = est.dt_s;
  }
  const double dt = probe.m.dt_s;

  // Only the runs that compare thread counts use two threads: the skin and sensitivity checks do
  // not need them.
  const Outcome one = run_packing(1, 2e-6, dt);
  const Outcome two = run_packing(2, 2e-6, dt);
  const Outcome again = run_packing(2, 2e-6, dt);
  const Outcome wide = run_packing(1, 6e-6, dt);
  const Outcome nudged = run_packing(1, 2e-6, dt, /*perturb=*/true);

  // The run did something: frictional contacts with history exist and the plane carries load.
  EXPECT_GT(one.sliding_history, 10u);
  EXPECT_GT(one.top_force, 0.0);  // particles push the top plane up
  EXPECT_GT(one.builds, 1);

  EXPECT_EQ(hash_hex(one.hash), hash_hex(two.hash)) << "1 vs 2 threads";
  EXPECT_EQ(hash_hex(two.hash), hash_hex(again.hash)) << "repeat";
  // A wider skin: other candidate pairs and another rebuild history, the same physics.
  EXPECT_NE(wide.builds, one.builds);
  EXPECT_GT(wide.candidates, one.candidates);
  EXPECT_EQ(hash_hex(one.hash), hash_hex(wide.hash)) << "skin 2 µm vs 6 µm";
  // The hash sees a one-ulp change of one initial velocity.
  EXPECT_NE(hash_hex(one.hash), hash_hex(nudged.hash));
}

}  // namespace
}  // namespace flexdem
