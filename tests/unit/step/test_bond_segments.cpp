// Bond segments (step/bond_segments.hpp): the bond stage adds each bond's loads into per-segment
// records, and the gather sums a particle's records in segment order. These tests check the
// bookkeeping on bond lists of several segments, and that the forces and torques it produces are
// the sums of the individual bonds' loads.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <vector>

#include "laws/parallel_bond.hpp"
#include "step/bond_segments.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

TEST(BondSegments, every_bond_end_has_a_record_of_its_own_particle_listed_in_segment_order) {
  // Random bonds over 700 particles, sorted as the bond store keeps them: about 4.4 segments.
  constexpr std::size_t n = 700, nb = 4500;
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<std::uint32_t> pick(0, n - 1);
  std::set<std::pair<std::uint32_t, std::uint32_t>> pairs;
  while (pairs.size() < nb) {
    const std::uint32_t a = pick(rng), b = pick(rng);
    if (a != b) pairs.insert({std::min(a, b), std::max(a, b)});
  }
  avec<std::uint32_t> bi, bj;
  for (const auto& [a, b] : pairs) bi.push_back(a), bj.push_back(b);
  const BondSegments s = build_bond_segments(n, bi, bj);
  ASSERT_EQ(s.segments(), (nb + BondSegments::kBonds - 1) / BondSegments::kBonds);
  ASSERT_EQ(s.record.size(), s.first_record.back());
  ASSERT_EQ(s.acc.size(), s.record.size() * BondSegments::kStride);
  // Owner of each record, from the per-particle lists.
  std::vector<std::uint32_t> owner(s.record.size(), n);
  for (std::uint32_t a = 0; a < n; ++a)
    for (std::uint32_t k = s.offset[a]; k < s.offset[a + 1]; ++k) {
      EXPECT_EQ(owner[s.record[k]], n) << "record listed twice";
      owner[s.record[k]] = a;
      if (k > s.offset[a]) {
        EXPECT_LT(s.record[k - 1], s.record[k]) << "not in segment order";
      }
    }
  for (std::size_t g = 0; g < s.segments(); ++g) {
    const std::size_t k0 = g * BondSegments::kBonds, k1 = std::min(nb, k0 + BondSegments::kBonds);
    const std::uint32_t nrec = s.first_record[g + 1] - s.first_record[g];
    std::set<std::uint32_t> in_segment;
    for (std::size_t k = k0; k < k1; ++k) {
      ASSERT_LT(s.li[k], nrec);
      ASSERT_LT(s.lj[k], nrec);
      EXPECT_EQ(owner[s.first_record[g] + s.li[k]], bi[k]);
      EXPECT_EQ(owner[s.first_record[g] + s.lj[k]], bj[k]);
      in_segment.insert(bi[k]), in_segment.insert(bj[k]);
    }
    // One record per particle the segment touches, and no other.
    EXPECT_EQ(in_segment.size(), nrec);
  }
}

TEST(BondSegments, forces_and_torques_equal_the_sum_of_each_bonds_loads_across_segments) {
  // A 12 x 12 x 12 simple-cubic block bonded to its 6 neighbours: 4752 bonds, 5 segments, no
  // contact (1 um gaps). Random motions for 40 steps give every bond a load in every component;
  // then each particle's force and torque must equal the plain sum of its bonds' loads.
  const double r = 15e-6, spacing = 31e-6;
  const Model m = testing::alumina_model(2e-10, 1.0, 0.0, 0.5e-6);
  State s;
  constexpr int L = 12;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> vel(0.0, 0.05);
  for (int x = 0; x < L; ++x)
    for (int y = 0; y < L; ++y)
      for (int z = 0; z < L; ++z) {
        s.particles.add((x * L + y) * L + z, {x * spacing, y * spacing, z * spacing}, r, r, 3980);
        const std::size_t k = s.particles.size() - 1;
        s.particles.set_vel(k, {vel(rng), vel(rng), vel(rng)});
        s.particles.set_omega(k, Vec3{vel(rng), vel(rng), vel(rng)} / r);
      }
  for (int x = 0; x < L; ++x)
    for (int y = 0; y < L; ++y)
      for (int z = 0; z < L; ++z) {
        const std::uint32_t k = (x * L + y) * L + z;
        if (z + 1 < L) testing::bond(m, s, k, k + 1, 1e15, 1e15 / 1.16, 11e-6);
        if (y + 1 < L) testing::bond(m, s, k, k + L, 1e15, 1e15 / 1.16, 11e-6);
        if (x + 1 < L) testing::bond(m, s, k, k + L * L, 1e15, 1e15 / 1.16, 11e-6);
      }
  s.bonds.parallel().sort_by_ids();
  ASSERT_EQ(s.bonds.size(), 3u * L * L * (L - 1));
  Engine e(m, s);
  ASSERT_GE(std::get<0>(e.workspace().bonds).segments.segments(), 4u);
  e.run(40);
  ASSERT_EQ(s.contacts.size(), 0u);  // no candidate pair: bonds alone load the particles
  // Loads at the current state (dt = 0: the history is only rotated onto the current normal,
  // which it already has), as refresh() evaluates them.
  const State before = s;
  e.refresh();
  const Particles& p = before.particles;
  const Bonds& b = before.bonds.parallel();
  std::vector<double> F(6 * p.size(), 0.0);
  double fmax = 0, tmax = 0;
  for (std::size_t k = 0; k < b.size(); ++k) {
    const std::uint32_t i = b.i[k], j = b.j[k];
    const laws::ParallelBond::Geometry g{p.x[j] - p.x[i], p.y[j] - p.y[i], p.z[j] - p.z[i],
                                         p.radius[i],     p.radius[j],     p.vx[j] - p.vx[i],
                                         p.vy[j] - p.vy[i], p.vz[j] - p.vz[i], p.wx[i],
                                         p.wy[i],         p.wz[i],         p.wx[j],
                                         p.wy[j],         p.wz[j]};
    const laws::ParallelBond::Params prm{b.col[Bonds::Law::col_kn][k], b.col[Bonds::Law::col_kt][k], b.col[Bonds::Law::col_rb][k], b.col[Bonds::Law::col_hertz_k][k]};
    laws::ParallelBond::History h{b.col[Bonds::Law::col_tension][k], b.col[Bonds::Law::col_fsx][k], b.col[Bonds::Law::col_fsy][k], b.col[Bonds::Law::col_fsz][k], b.col[Bonds::Law::col_mn][k], b.col[Bonds::Law::col_msx][k],
                                  b.col[Bonds::Law::col_msy][k],     b.col[Bonds::Law::col_msz][k], b.col[Bonds::Law::col_nx][k],  b.col[Bonds::Law::col_ny][k],  b.col[Bonds::Law::col_nz][k]};
    laws::ParallelBond::Load o;
    laws::ParallelBond::eval(g, prm, h, 0.0, o);
    const double fi[6] = {-o.fx, -o.fy, -o.fz, o.mix, o.miy, o.miz};
    const double fj[6] = {o.fx, o.fy, o.fz, o.mjx, o.mjy, o.mjz};
    for (int c = 0; c < 6; ++c) F[6 * i + c] += fi[c], F[6 * j + c] += fj[c];
    fmax = std::max(fmax, std::hypot(o.fx, o.fy, o.fz));
    tmax = std::max(tmax, std::hypot(o.mjx, o.mjy, o.mjz));
  }
  ASSERT_GT(fmax, 0.0);
  ASSERT_GT(tmax, 0.0);
  const Particles& q = s.particles;
  for (std::size_t a = 0; a < q.size(); ++a) {
    const double got[6] = {q.fx[a], q.fy[a], q.fz[a], q.tx[a], q.ty[a], q.tz[a]};
    for (int c = 0; c < 6; ++c)
      ASSERT_NEAR(got[c], F[6 * a + c], 1e-12 * (c < 3 ? fmax : tmax))
          << "particle " << a << " component " << c;
  }
}

}  // namespace
}  // namespace flexdem
