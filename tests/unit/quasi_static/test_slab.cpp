// The slabs of a distributed static run (quasi_static/slab.hpp), made for each rank of three on
// one process: each slab holds every pair partner its owned particles need, the shares of the
// ranks put back together give the whole state to the bit, and what a rank holds as ghosts
// never reaches the whole state.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <limits>
#include <random>
#include <type_traits>
#include <vector>

#include "io/checkpoint_state.hpp"
#include "quasi_static/slab.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

namespace qs = quasi_static;

constexpr int kRanks = 3;
constexpr double kSpacing = 32e-6, kRadius = 15e-6;

// A bonded 24 x 3 x 3 lattice with the positions, velocities and orientations jittered, some
// bond history, and candidate contacts (with tangential history) between bonded neighbours.
State scene(const Model& m) {
  State s;
  testing::bonded_lattice(m, s, {24, 3, 3}, kSpacing, kRadius, 1e15, 1e15 / 1.16, 11e-6, 3e-6);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Particles& p = s.particles;
  // Mirrored in x, so that rank 0's slab holds the highest ids and the ranks' order is not the
  // ids' (only the bookkeeping is tested here, no force).
  for (std::size_t a = 0; a < p.size(); ++a) {
    p.x[a] = -p.x[a] + 1e-7 * u(rng), p.vx[a] = u(rng), p.wz[a] = u(rng), p.fx[a] = u(rng);
    p.qw[a] = 0.9, p.qx[a] = 0.1 * u(rng);
  }
  s.bonds.for_each([&](auto& b) {
    for (auto& c : b.col)
      for (double& v : c) v += 1e-9 * u(rng);
    for (std::size_t k = 0; k < b.size(); k += 7) {
      s.contacts.i.push_back(b.i[k]), s.contacts.j.push_back(b.j[k]);
      s.contacts.dtx.push_back(u(rng)), s.contacts.dty.push_back(u(rng)), s.contacts.dtz.push_back(u(rng));
    }
  });
  s.step = 5;
  return s;
}

TEST(QuasiStaticSlab, each_slab_holds_its_owned_particles_bond_partners_and_the_halo) {
  const Model m = testing::alumina_model(0.0);
  const State s = scene(m);
  const std::vector<double> x(s.particles.x.begin(), s.particles.x.end());
  const double halo = 2.5 * kSpacing;
  for (int r = 0; r < kRanks; ++r) {
    const qs::Layout wl = qs::slab_layout(x, r, kRanks);
    const qs::Slab sl = qs::make_slab(s, wl, halo);
    const std::size_t n = s.particles.size(), held = sl.state.particles.size();
    ASSERT_LT(held, n) << "rank " << r;
    std::vector<std::uint32_t> slab_of(n, ~0u);
    for (std::size_t k = 0; k < held; ++k) slab_of[sl.whole[k]] = static_cast<std::uint32_t>(k);
    // The owned particles, with their rows; every other particle within the halo.
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t a = 0; a < n; ++a)
      if (wl.owned[a]) lo = std::min(lo, x[a]), hi = std::max(hi, x[a]);
    for (std::size_t a = 0; a < n; ++a) {
      if (wl.owned[a]) {
        ASSERT_NE(slab_of[a], ~0u) << "owned particle " << a;
        EXPECT_TRUE(sl.layout.owned[slab_of[a]]);
        EXPECT_EQ(sl.layout.global[slab_of[a]], wl.global[a]);
      } else if (x[a] >= lo - halo && x[a] <= hi + halo) {
        ASSERT_NE(slab_of[a], ~0u) << "particle " << a << " within the halo";
        EXPECT_FALSE(sl.layout.owned[slab_of[a]]);
      }
    }
    EXPECT_EQ(sl.layout.local.size(), wl.local.size());
    // Every bond with an owned end is in the slab, between the same particles.
    std::size_t t = 0;
    s.bonds.for_each([&](const auto& b) {
      const auto& sb = std::get<std::decay_t<decltype(b)>>(sl.state.bonds.tables);
      const std::vector<std::uint32_t>& bw = sl.bond_whole[t++];
      std::vector<std::uint8_t> in_slab(b.size(), 0);
      for (std::size_t k = 0; k < sb.size(); ++k) {
        in_slab[bw[k]] = 1;
        EXPECT_EQ(sl.whole[sb.i[k]], b.i[bw[k]]);
        EXPECT_EQ(sl.whole[sb.j[k]], b.j[bw[k]]);
        EXPECT_EQ(sb.col[0][k], b.col[0][bw[k]]);
      }
      for (std::size_t k = 0; k < b.size(); ++k)
        if (wl.owned[b.i[k]] || wl.owned[b.j[k]]) {
          EXPECT_TRUE(in_slab[k]) << "bond " << k;
        }
    });
  }
}

TEST(QuasiStaticSlab, the_ranks_shares_give_back_the_whole_state_to_the_bit_without_their_ghosts) {
  const Model m = testing::alumina_model(0.0);
  const State s = scene(m);
  const std::vector<double> x(s.particles.x.begin(), s.particles.x.end());
  std::vector<qs::Slab> slabs;
  for (int r = 0; r < kRanks; ++r) {
    slabs.push_back(qs::make_slab(s, qs::slab_layout(x, r, kRanks), 2.5 * kSpacing));
    // Ghosts are another rank's to report: spoil them here, and they must not show.
    qs::Slab& sl = slabs.back();
    Particles& p = sl.state.particles;
    for (std::size_t k = 0; k < p.size(); ++k)
      if (!sl.layout.owned[k]) p.x[k] = p.vx[k] = p.qw[k] = std::numeric_limits<double>::quiet_NaN();
    sl.state.bonds.for_each([&](auto& b) {
      for (std::size_t k = 0; k < b.size(); ++k)
        if (!sl.layout.owned[b.i[k]]) b.col[0][k] = std::numeric_limits<double>::quiet_NaN();
    });
  }
  State w = qs::begin_whole(slabs[0]);
  for (const qs::Slab& sl : slabs) qs::unpack_owned(qs::pack_owned(sl), w);
  qs::end_whole(w);
  EXPECT_EQ(io::state_bits_hash(w), io::state_bits_hash(s));
  ASSERT_EQ(w.particles.size(), s.particles.size());
  const auto wa = w.particles.double_arrays();
  const auto sa = s.particles.double_arrays();
  for (std::size_t f = 0; f < wa.size(); ++f)
    for (std::size_t a = 0; a < s.particles.size(); ++a)
      ASSERT_EQ(std::bit_cast<std::uint64_t>((*wa[f])[a]), std::bit_cast<std::uint64_t>((*sa[f])[a]))
          << "field " << f << ", particle " << a;
  EXPECT_EQ(w.particles.id, s.particles.id);
  s.bonds.for_each([&](const auto& b) {
    const auto& wb = std::get<std::decay_t<decltype(b)>>(w.bonds.tables);
    ASSERT_EQ(wb.size(), b.size());
    for (std::size_t k = 0; k < b.size(); ++k) {
      EXPECT_EQ(wb.i[k], b.i[k]);
      EXPECT_EQ(wb.j[k], b.j[k]);
      EXPECT_EQ(wb.id_i[k], b.id_i[k]);
      for (std::size_t c = 0; c < b.col.size(); ++c)
        ASSERT_EQ(std::bit_cast<std::uint64_t>(wb.col[c][k]), std::bit_cast<std::uint64_t>(b.col[c][k]))
            << "bond " << k << ", column " << c;
    }
  });
  // Each candidate once, from the rank of its first end, with its history, in the whole
  // state's (id_i, id_j) order.
  ASSERT_EQ(w.contacts.size(), s.contacts.size());
  for (std::size_t k = 0; k < s.contacts.size(); ++k) {
    EXPECT_EQ(w.contacts.i[k], s.contacts.i[k]) << "candidate " << k;
    EXPECT_EQ(w.contacts.j[k], s.contacts.j[k]) << "candidate " << k;
    EXPECT_EQ(w.contacts.dtx[k], s.contacts.dtx[k]) << "candidate " << k;
    EXPECT_EQ(w.contacts.dtz[k], s.contacts.dtz[k]) << "candidate " << k;
  }
  EXPECT_EQ(w.step, s.step);
}

}  // namespace
}  // namespace flexdem
