// Verlet list (neighbor/verlet_list.hpp): the cell-list build finds exactly the unbonded pairs
// closer than r_i + r_j + skin (checked against the O(n^2) reference and an independent loop),
// it carries tangential history over by particle-id pair, and it asks for a rebuild exactly when
// some particle has moved more than skin/2.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "core/bonds.hpp"
#include "core/contacts.hpp"
#include "core/particles.hpp"
#include "neighbor/partners.hpp"
#include "neighbor/verlet_list.hpp"

namespace flexdem {
namespace {

using IdPair = std::pair<std::int64_t, std::int64_t>;

struct Assembly {
  Particles p;
  Bonds bonds;
  Partners bonded;
  std::set<IdPair> bonded_ids;
};

struct Spec {
  std::uint64_t seed;
  int n;
  Vec3 box;            // particle centres uniform in [0, box) [m]
  double rmin, ratio;  // radii uniform in [rmin, ratio rmin]
  double shell;        // contact radius = r + shell
  double bond_frac;    // fraction of particles that get a bond to a near neighbour
  double cluster = 0;  // if > 0: half the particles sit in a dense corner cube of this side [m]
  bool index_ids = false;  // ids equal to storage indices (the generator's numbering)
};

/// Random polydisperse assembly (overlaps allowed: this is geometry only). Ids are unique, not
/// contiguous, and in random storage order, so id order and storage order differ; or, with
/// index_ids, the storage indices (the rebuild's other branch).
Assembly make(const Spec& sp) {
  std::mt19937_64 rng(sp.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  Assembly a;
  std::vector<std::int64_t> ids(static_cast<std::size_t>(sp.n));
  for (int k = 0; k < sp.n; ++k) ids[static_cast<std::size_t>(k)] = sp.index_ids ? k : 5 + 3 * k;
  if (!sp.index_ids) std::shuffle(ids.begin(), ids.end(), rng);
  for (int k = 0; k < sp.n; ++k) {
    const double r = sp.rmin * (1.0 + (sp.ratio - 1.0) * u01(rng));
    const Vec3 b =
        (sp.cluster > 0 && k % 2 == 0) ? Vec3{sp.cluster, sp.cluster, sp.cluster} : sp.box;
    const Vec3 c{b.x * u01(rng), b.y * u01(rng), b.z * u01(rng)};
    a.p.add(ids[static_cast<std::size_t>(k)], c, r, r + sp.shell, 3980.0);
  }
  // Bond some particles to a near neighbour (within the contact radii + 2 µm), so bonded pairs
  // are exactly the ones the list would otherwise contain.
  const std::size_t n = a.p.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (u01(rng) >= sp.bond_frac) continue;
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const double d = norm(a.p.pos(j) - a.p.pos(i));
      if (d >= a.p.contact_radius[i] + a.p.contact_radius[j] + 2e-6) continue;
      const IdPair key = std::minmax(a.p.id[i], a.p.id[j]);
      if (a.bonded_ids.count(key)) continue;
      a.bonded_ids.insert(key);
      const Vec3 nrm = (a.p.pos(j) - a.p.pos(i)) / d;
      a.bonds.add(a.p.id[i], a.p.id[j], static_cast<std::uint32_t>(i),
                  static_cast<std::uint32_t>(j), 1e15, 1e15 / 1.16, 11e-6, 0.0, nrm.x, nrm.y,
                  nrm.z);
      break;
    }
  }
  a.bonded = build_partners(n, a.bonds.i, a.bonds.j, a.p.id);
  return a;
}

/// Id pairs of a Contacts list in stored order.
std::vector<IdPair> id_pairs(const Particles& p, const Contacts& c) {
  std::vector<IdPair> out;
  for (std::size_t k = 0; k < c.size(); ++k) out.emplace_back(p.id[c.i[k]], p.id[c.j[k]]);
  return out;
}

/// Independent O(n^2) loop: all pairs with |x_j - x_i| < r_i + r_j + skin that are not bonded.
std::vector<IdPair> reference(const Assembly& a, double skin, bool contact_radius) {
  const avec<double>& r = contact_radius ? a.p.contact_radius : a.p.radius;
  std::vector<IdPair> out;
  for (std::size_t i = 0; i < a.p.size(); ++i)
    for (std::size_t j = i + 1; j < a.p.size(); ++j) {
      const Vec3 d = a.p.pos(j) - a.p.pos(i);
      const double cut = r[i] + r[j] + skin;
      if (dot(d, d) >= cut * cut) continue;
      const IdPair key = std::minmax(a.p.id[i], a.p.id[j]);
      if (!a.bonded_ids.count(key)) out.push_back(key);
    }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(VerletList, equals_brute_force_on_random_polydisperse_assemblies) {
  const std::vector<Spec> specs = {
      // dense, equal radii / radius ratio 3, with and without a 6 µm shell
      {1, 400, {300e-6, 300e-6, 300e-6}, 10e-6, 1.0, 0.0, 0.3},
      {2, 400, {300e-6, 300e-6, 300e-6}, 8e-6, 3.0, 0.0, 0.3},
      {3, 400, {300e-6, 300e-6, 300e-6}, 8e-6, 3.0, 6e-6, 0.5},
      {4, 600, {800e-6, 120e-6, 120e-6}, 8e-6, 3.0, 6e-6, 0.5},  // beam-like box
      // dilute with a dense corner cluster: the grid is coarsened to bound the cell count
      {5, 400, {5e-3, 5e-3, 5e-3}, 8e-6, 3.0, 0.0, 0.3, 150e-6},
      {6, 200, {60e-6, 60e-6, 60e-6}, 8e-6, 3.0, 6e-6, 0.5},  // very dense, one or two cells
      // ids equal to storage indices: compared as indices, no id sort
      {7, 400, {300e-6, 300e-6, 300e-6}, 8e-6, 3.0, 6e-6, 0.5, 0, true},
      {8, 600, {800e-6, 120e-6, 120e-6}, 8e-6, 3.0, 6e-6, 0.5, 0, true},
      {9, 400, {5e-3, 5e-3, 5e-3}, 8e-6, 3.0, 0.0, 0.3, 150e-6, true},
  };
  int checked_with_bonds = 0;
  for (const Spec& sp : specs) {
    const Assembly a = make(sp);
    for (bool cr : {false, true}) {
      for (double skin : {0.0, 0.5e-6, 2e-6, 20e-6}) {
        Contacts c;
        verlet_rebuild(a.p, a.bonded, skin, cr, c);
        const std::vector<IdPair> got = id_pairs(a.p, c);
        // Stored with id_i < id_j and ordered by (id_i, id_j), as documented.
        for (const IdPair& q : got) ASSERT_LT(q.first, q.second);
        ASSERT_TRUE(std::is_sorted(got.begin(), got.end()));
        const auto brute = brute_force_pairs(a.p, a.bonded, skin, cr);
        EXPECT_EQ(got, brute) << "seed " << sp.seed << " skin " << skin << " contact radius " << cr;
        EXPECT_EQ(brute, reference(a, skin, cr)) << "seed " << sp.seed << " skin " << skin;
        EXPECT_EQ(c.ref_x.size(), a.p.size());
        EXPECT_EQ(c.built_with_contact_radius, cr);
        EXPECT_EQ(c.dtx.size(), c.size());
        // The assemblies are dense enough that the answer is not trivial, and bonds matter:
        // with no exclusions the list has the bonded pairs in range in addition.
        if (skin > 0) {
          EXPECT_GT(got.size(), 20u) << "seed " << sp.seed;
        }
        Contacts all;
        verlet_rebuild(a.p, Partners{}, skin, cr, all);
        const std::vector<IdPair> every = id_pairs(a.p, all);
        const auto in_range = static_cast<std::size_t>(std::count_if(
            a.bonded_ids.begin(), a.bonded_ids.end(),
            [&](const IdPair& q) { return std::binary_search(every.begin(), every.end(), q); }));
        EXPECT_EQ(all.size(), c.size() + in_range);
        if (in_range > 0) ++checked_with_bonds;
      }
    }
  }
  EXPECT_GT(checked_with_bonds, 20);
}

TEST(VerletList, tangential_history_survives_a_rebuild_by_id_pair) {
  Assembly a = make({11, 300, {250e-6, 250e-6, 250e-6}, 8e-6, 3.0, 0.0, 0.3});
  const double skin = 2e-6;
  Contacts c;
  verlet_rebuild(a.p, a.bonded, skin, false, c);
  ASSERT_GT(c.size(), 50u);
  // A history that names its pair: d_t = (id_i, -id_j, id_i id_j) nm.
  auto hist = [](const IdPair& q) {
    return Vec3{1e-9 * static_cast<double>(q.first), -1e-9 * static_cast<double>(q.second),
                1e-9 * static_cast<double>(q.first * q.second)};
  };
  std::map<IdPair, Vec3> before;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const IdPair q{a.p.id[c.i[k]], a.p.id[c.j[k]]};
    const Vec3 h = hist(q);
    c.dtx[k] = h.x, c.dty[k] = h.y, c.dtz[k] = h.z;
    before[q] = h;
  }
  // Move every particle by up to 0.8 skin: pairs leave and enter the list, storage is unchanged.
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::size_t k = 0; k < a.p.size(); ++k) {
    const Vec3 d{u(rng), u(rng), u(rng)};
    a.p.set_pos(k, a.p.pos(k) + d * (0.8 * skin / std::sqrt(3.0)));
  }
  verlet_rebuild(a.p, a.bonded, skin, false, c);
  EXPECT_EQ(id_pairs(a.p, c), brute_force_pairs(a.p, a.bonded, skin, false));
  EXPECT_EQ(c.builds, 2);
  int kept = 0, fresh = 0;
  std::set<IdPair> now;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const IdPair q{a.p.id[c.i[k]], a.p.id[c.j[k]]};
    now.insert(q);
    const Vec3 h{c.dtx[k], c.dty[k], c.dtz[k]};
    const auto it = before.find(q);
    if (it != before.end()) {
      ++kept;
      EXPECT_EQ(h, it->second) << "pair " << q.first << "-" << q.second;
    } else {
      ++fresh;
      EXPECT_EQ(h, Vec3{}) << "new pair " << q.first << "-" << q.second;
    }
  }
  int left = 0;
  for (const auto& [q, h] : before) left += now.count(q) ? 0 : 1;
  EXPECT_GT(kept, 50);
  EXPECT_GT(fresh, 0);  // the moves were large enough to change the list both ways
  EXPECT_GT(left, 0);
}

TEST(VerletList, needs_rebuild_exactly_when_a_particle_moved_more_than_half_the_skin) {
  Assembly a = make({21, 200, {200e-6, 200e-6, 200e-6}, 8e-6, 3.0, 6e-6, 0.3});
  const double skin = 2e-6;
  Contacts c;
  EXPECT_TRUE(verlet_needs_rebuild(a.p, c, skin, false));  // no list yet
  verlet_rebuild(a.p, a.bonded, skin, false, c);
  EXPECT_FALSE(verlet_needs_rebuild(a.p, c, skin, false));
  EXPECT_TRUE(verlet_needs_rebuild(a.p, c, skin, true));  // the radius mode changed
  const std::size_t k = 137;
  const Vec3 x0 = a.p.pos(k), dir = Vec3{2, -3, 6} / 7.0;
  // Every particle moves a little below skin/2: no rebuild.
  for (std::size_t q = 0; q < a.p.size(); ++q) a.p.set_pos(q, a.p.pos(q) + dir * (0.45 * skin));
  EXPECT_FALSE(verlet_needs_rebuild(a.p, c, skin, false));
  for (std::size_t q = 0; q < a.p.size(); ++q) a.p.set_pos(q, a.p.pos(q) - dir * (0.45 * skin));
  for (double f : {0.1, 0.3, 0.49, 0.499}) {
    a.p.set_pos(k, x0 + dir * (f * skin));
    EXPECT_FALSE(verlet_needs_rebuild(a.p, c, skin, false)) << f << " skin";
  }
  for (double f : {0.501, 0.51, 0.7, 3.0}) {
    a.p.set_pos(k, x0 + dir * (f * skin));
    EXPECT_TRUE(verlet_needs_rebuild(a.p, c, skin, false)) << f << " skin";
  }
  // Below skin/2 the list is still complete: every pair now within r_i + r_j (no skin) was in it.
  a.p.set_pos(k, x0 + dir * (0.499 * skin));
  for (std::size_t q = 0; q < a.p.size(); ++q)
    if (q != k) a.p.set_pos(q, a.p.pos(q) - dir * (0.49 * skin));
  ASSERT_FALSE(verlet_needs_rebuild(a.p, c, skin, false));
  const auto touching = brute_force_pairs(a.p, a.bonded, 0.0, false);
  const auto listed = id_pairs(a.p, c);
  for (const IdPair& q : touching)
    EXPECT_TRUE(std::binary_search(listed.begin(), listed.end(), q))
        << "pair " << q.first << "-" << q.second << " touches but is not listed";
  EXPECT_GT(touching.size(), 10u);
}

TEST(VerletList, rebuilding_through_an_outer_list_gives_the_grid_search_s_list_pair_for_pair) {
  // Two lists follow the same particles: one rebuilt by the grid search, one through an outer
  // list. The particles jitter, sometimes half of them jump, and they are shrunk affinely (as in the
  // generator's compaction, positions and the lists' references together); whenever the list
  // needs a rebuild both are rebuilt and must be equal, pair for pair and in order. The outer
  // list must have been reused, and rebuilt when the motion took particles too far.
  for (const bool index_ids : {false, true}) {
    Spec sp{31, 500, {300e-6, 300e-6, 300e-6}, 8e-6, 2.0, 6e-6, 0.3};
    sp.index_ids = index_ids;
    Assembly a = make(sp);
    const double skin = 1.5e-6;
    Contacts grid, through;
    OuterList outer;
    std::mt19937_64 rng(123);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    int rebuilds = 0;
    for (int step = 0; step < 300; ++step) {
      if (step % 25 == 10) {  // an affine stage of 0.4 %
        const double g = 0.996;
        for (std::size_t k = 0; k < a.p.size(); ++k) a.p.set_pos(k, a.p.pos(k) * g);
        for (Contacts* c : {&grid, &through}) {
          for (std::size_t k = 0; k < c->ref_x.size(); ++k)
            c->ref_x[k] *= g, c->ref_y[k] *= g, c->ref_z[k] *= g;
          c->affine_since_build *= g;
        }
      }
      for (std::size_t k = 0; k < a.p.size(); ++k) {
        Vec3 d{0.15e-6 * u(rng), 0.15e-6 * u(rng), 0.15e-6 * u(rng)};
        if (step % 97 == 50 && k % 2 == 0) {  // half of them jump by 3 inner skins
          const Vec3 dir{u(rng), u(rng), u(rng)};
          d = d + dir / norm(dir) * (3.0 * skin);
        }
        a.p.set_pos(k, a.p.pos(k) + d);
      }
      const bool need = verlet_needs_rebuild(a.p, through, skin, true);
      ASSERT_EQ(need, verlet_needs_rebuild(a.p, grid, skin, true));
      if (!need) continue;
      ++rebuilds;
      verlet_rebuild(a.p, a.bonded, skin, true, grid);
      verlet_rebuild(a.p, a.bonded, skin, true, through, outer);
      ASSERT_EQ(through.size(), grid.size()) << "step " << step;
      ASSERT_TRUE(std::equal(grid.i.begin(), grid.i.end(), through.i.begin())) << step;
      ASSERT_TRUE(std::equal(grid.j.begin(), grid.j.end(), through.j.begin())) << step;
      EXPECT_EQ(id_pairs(a.p, through), brute_force_pairs(a.p, a.bonded, skin, true));
      EXPECT_EQ(through.builds, grid.builds);
    }
    EXPECT_GT(rebuilds, 20);
    EXPECT_GE(outer.builds, 3);             // the motion outran it now and then
    EXPECT_LT(outer.builds, rebuilds / 2);  // and it was reused in between
    // The pair nearest beyond the outer cut-off, brought inside the inner one by moving one of
    // its particles: the outer list cannot hold it, so it must not be taken as covering.
    outer.invalidate();
    verlet_rebuild(a.p, a.bonded, skin, true, through, outer);  // a fresh outer list
    verlet_rebuild(a.p, a.bonded, skin, true, through, outer);  // and an inner list from it
    EXPECT_TRUE(outer.covers(a.p, through, skin, true));
    const auto outer_pairs = [&] {
      std::set<IdPair> q;
      for (std::size_t k = 0; k < outer.i.size(); ++k)
        q.emplace(a.p.id[outer.i[k]], a.p.id[outer.j[k]]);
      return q;
    }();
    const auto wide = brute_force_pairs(a.p, a.bonded, 3.0 * outer.skin_outer_m, true);
    std::map<std::int64_t, std::size_t> at_id;
    for (std::size_t k = 0; k < a.p.size(); ++k) at_id[a.p.id[k]] = k;
    std::size_t ia = 0, ib = 0;
    double gap = 1e300;  // the smallest surface gap of the contact radii beyond the outer list
    for (const auto& q : wide) {
      if (outer_pairs.count(q)) continue;
      const std::size_t u0 = at_id[q.first], u1 = at_id[q.second];
      const double g = norm(a.p.pos(u1) - a.p.pos(u0)) - a.p.contact_radius[u0] -
                       a.p.contact_radius[u1];
      if (g < gap) gap = g, ia = u0, ib = u1;
    }
    ASSERT_LT(gap, 1e300);
    EXPECT_GE(gap, outer.skin_outer_m);
    const Vec3 dir = (a.p.pos(ib) - a.p.pos(ia)) / norm(a.p.pos(ib) - a.p.pos(ia));
    a.p.set_pos(ia, a.p.pos(ia) + dir * (gap - 0.5 * skin));  // now 0.5 skin apart
    EXPECT_FALSE(outer.covers(a.p, through, skin, true));
    verlet_rebuild(a.p, a.bonded, skin, true, through, outer);
    EXPECT_EQ(id_pairs(a.p, through), brute_force_pairs(a.p, a.bonded, skin, true));
    // A list it did not produce (here: rebuilt without it) is never taken as covered.
    verlet_rebuild(a.p, a.bonded, skin, true, through);
    EXPECT_FALSE(outer.covers(a.p, through, skin, true));
  }
}

}  // namespace
}  // namespace flexdem
