#include "neighbor/verlet_list.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/blocks.hpp"
#include "core/parallel.hpp"
#include "neighbor/cell_grid.hpp"

namespace flexdem {

namespace {

const avec<double>& radii(const Particles& p, bool use_contact_radius) {
  return use_contact_radius ? p.contact_radius : p.radius;
}

bool is_bonded(const Partners& bonded, std::uint32_t a, std::uint32_t b) {
  if (bonded.offset.empty()) return false;
  for (std::uint32_t k = bonded.offset[a]; k < bonded.offset[a + 1]; ++k)
    if (bonded.partner[k] == b) return true;
  return false;
}

/// Cells of 2 r_max + skin: any candidate pair is closer than that, so neighbours lie in
/// adjacent cells.
CellGrid make_grid(const Particles& p, const avec<double>& r, double skin) {
  double rmax = 0;
  for (std::size_t a = 0; a < p.size(); ++a) rmax = std::max(rmax, r[a]);
  return make_cell_grid(p, 2.0 * rmax + skin);
}

}  // namespace

bool verlet_needs_rebuild(const Particles& p, const Contacts& c, double skin,
                          bool use_contact_radius) {
  const std::size_t n = p.size();
  if (c.ref_x.size() != n || c.builds == 0 || c.built_with_contact_radius != use_contact_radius)
    return true;
  // A pair left out at the build was at least r_i + r_j + skin apart. After an affine shrink G of
  // all positions (generation only) and individual displacements of at most d (measured from the
  // affinely moved reference), it is at least G (r_i + r_j + skin) - 2 d apart: still out of
  // contact while 2 d + (1 - G) 2 r_max <= G skin. Without affine motion (G = 1) this is the
  // usual d <= skin/2.
  const double G = c.affine_since_build;
  double rmax = 0;
  if (G != 1.0) {
    const avec<double>& r = radii(p, use_contact_radius);
    for (std::size_t a = 0; a < n; ++a) rmax = std::max(rmax, r[a]);
  }
  const double room = 0.5 * (G * skin - (1.0 - G) * 2.0 * rmax);
  if (room <= 0) return true;
  const double lim2 = room * room;
  // Largest squared displacement per block, then over blocks (a maximum is exact in any order).
  const std::size_t nblk = (n + kWorkBlock - 1) / kWorkBlock;
  std::vector<double> block_worst(nblk, 0.0);
  parallel::for_each_block(nblk, [&](std::size_t b) {
    // Restrict pointers in the loop's own scope, so that the loop vectorises (velocity_verlet.cpp).
    const double *__restrict x = p.x.data(), *__restrict y = p.y.data(), *__restrict z = p.z.data();
    const double *__restrict rx = c.ref_x.data(), *__restrict ry = c.ref_y.data(),
                 *__restrict rz = c.ref_z.data();
    const std::size_t a0 = b * kWorkBlock, a1 = std::min(n, a0 + kWorkBlock);
    double worst = 0;
#pragma omp simd reduction(max : worst)
    for (std::size_t a = a0; a < a1; ++a) {
      const double dx = x[a] - rx[a], dy = y[a] - ry[a], dz = z[a] - rz[a];
      const double d2 = dx * dx + dy * dy + dz * dz;
      worst = d2 > worst ? d2 : worst;
    }
    block_worst[b] = worst;
  });
  double worst = 0;
  for (const double w : block_worst) worst = std::max(worst, w);
  return worst > lim2;
}

void verlet_rebuild(const Particles& p, const Partners& bonded, double skin,
                    bool use_contact_radius, Contacts& c) {
  const std::size_t n = p.size();
  const avec<double>& r = radii(p, use_contact_radius);
  const CellGrid g = make_grid(p, r, skin);
  const std::vector<std::uint32_t> by_id = p.index_by_id_sorted();

  // For each particle (in id order) its partners with a larger id, sorted by id. Two passes
  // (count, fill) keep the output order independent of the thread count.
  std::vector<std::vector<std::uint32_t>> nbrs(n);
  // Blocks of 128 particles: the lists do not depend on the blocks, only the balance does.
  for_blocks(n, 128, [&](std::size_t k0, std::size_t k1) {
    for (std::size_t k = k0; k < k1; ++k) {
      const std::uint32_t a = by_id[k];
      const std::int64_t ida = p.id[a];
      const double xa = p.x[a], ya = p.y[a], za = p.z[a], ra = r[a];
      auto& out = nbrs[k];
      g.for_each_near(xa, ya, za, [&](std::uint32_t b) {
        if (p.id[b] <= ida) return;
        const double dx = p.x[b] - xa, dy = p.y[b] - ya, dz = p.z[b] - za;
        const double cut = ra + r[b] + skin;
        if (dx * dx + dy * dy + dz * dz >= cut * cut) return;
        if (is_bonded(bonded, a, b)) return;
        out.push_back(b);
      });
      std::sort(out.begin(), out.end(), [&](auto u, auto v) { return p.id[u] < p.id[v]; });
    }
  });

  Contacts fresh;
  std::size_t total = 0;
  for (const auto& v : nbrs) total += v.size();
  fresh.i.reserve(total), fresh.j.reserve(total);
  for (std::size_t k = 0; k < n; ++k)
    for (std::uint32_t b : nbrs[k]) fresh.i.push_back(by_id[k]), fresh.j.push_back(b);
  fresh.dtx.assign(total, 0.0), fresh.dty.assign(total, 0.0), fresh.dtz.assign(total, 0.0);

  // Carry tangential history over by id pair: both lists are ordered by (id_i, id_j), so a
  // merge join finds the survivors in linear time.
  std::size_t o = 0;
  const std::size_t no = c.size();
  for (std::size_t k = 0; k < total && o < no; ++k) {
    const auto key = std::make_pair(p.id[fresh.i[k]], p.id[fresh.j[k]]);
    while (o < no && std::make_pair(p.id[c.i[o]], p.id[c.j[o]]) < key) ++o;
    if (o < no && std::make_pair(p.id[c.i[o]], p.id[c.j[o]]) == key) {
      fresh.dtx[k] = c.dtx[o], fresh.dty[k] = c.dty[o], fresh.dtz[k] = c.dtz[o];
    }
  }
  fresh.ref_x.assign(p.x.begin(), p.x.end());
  fresh.ref_y.assign(p.y.begin(), p.y.end());
  fresh.ref_z.assign(p.z.begin(), p.z.end());
  fresh.built_with_contact_radius = use_contact_radius;
  fresh.builds = c.builds + 1;
  c = std::move(fresh);
}

std::vector<std::pair<std::int64_t, std::int64_t>> brute_force_pairs(const Particles& p,
                                                                     const Partners& bonded,
                                                                     double skin,
                                                                     bool use_contact_radius) {
  const avec<double>& r = radii(p, use_contact_radius);
  std::vector<std::pair<std::int64_t, std::int64_t>> out;
  const std::size_t n = p.size();
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = 0; b < n; ++b) {
      if (p.id[a] >= p.id[b]) continue;
      const double dx = p.x[b] - p.x[a], dy = p.y[b] - p.y[a], dz = p.z[b] - p.z[a];
      const double cut = r[a] + r[b] + skin;
      if (dx * dx + dy * dy + dz * dz >= cut * cut) continue;
      if (is_bonded(bonded, static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b)))
        continue;
      out.emplace_back(p.id[a], p.id[b]);
    }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace flexdem
