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

/// True when every particle's id is its storage index.
bool ids_are_storage_indices(const Particles& p) {
  for (std::size_t a = 0; a < p.size(); ++a)
    if (p.id[a] != static_cast<std::int64_t>(a)) return false;
  return true;
}

}  // namespace

bool verlet_needs_rebuild(const Particles& p, const Contacts& c, double skin,
                          bool use_contact_radius, double worst_d2) {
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
  if (worst_d2 >= 0) return worst_d2 > lim2;
  // Largest squared displacement per block, then over blocks (a maximum is exact in any order).
  const std::size_t nblk = (n + kWorkBlock - 1) / kWorkBlock;
  std::vector<double> block_worst(nblk, 0.0);
  parallel::for_each_block(nblk, [&](std::size_t b) {
    const std::size_t a0 = b * kWorkBlock, a1 = std::min(n, a0 + kWorkBlock);
    const double worst = max_sq_displacement(p.x.data(), p.y.data(), p.z.data(), c.ref_x.data(),
                                             c.ref_y.data(), c.ref_z.data(), a0, a1);
    block_worst[b] = worst;
  });
  double worst = 0;
  for (const double w : block_worst) worst = std::max(worst, w);
  return worst > lim2;
}

namespace {

/// Every unbonded pair with |x_j - x_i| < r_i + r_j + skin, id_i < id_j, ordered by (id_i, id_j),
/// into i and j (storage indices), by a cell-grid search.
void grid_pairs(const Particles& p, const Partners& bonded, double skin, bool use_contact_radius,
                avec<std::uint32_t>& out_i, avec<std::uint32_t>& out_j) {
  const std::size_t n = p.size();
  const avec<double>& r = radii(p, use_contact_radius);
  // Cells of 2 r_max + skin: any candidate pair is closer than that, so neighbours lie in
  // adjacent cells. (Half-cells searched two out hold fewer candidates, but were slower: 10.9
  // against 10.3 s for the reference specimen's generation, at 0.6 particles per half-cell.)
  double rmax = 0;
  for (std::size_t a = 0; a < n; ++a) rmax = std::max(rmax, r[a]);
  const CellGrid g = make_cell_grid(p, 2.0 * rmax + skin);
  // Particles whose ids are their storage indices (the generator's, which numbers them in its
  // storage order) need no id sort, and ids compare as indices without reading p.id.
  const bool by_index = ids_are_storage_indices(p);
  std::vector<std::uint32_t> by_id;
  if (!by_index) by_id = p.index_by_id_sorted();

  // For each particle (in id order) its partners with a larger id, sorted by id, into one flat
  // buffer per block of 128 particles (the lists do not depend on the blocks, only the balance
  // does), with each particle's count; then concatenated in block order.
  const std::size_t nblk = (n + 127) / 128;
  std::vector<std::vector<std::uint32_t>> found(nblk);
  std::vector<std::uint32_t> count(n);
  // Centres and radii in the grid's item order, so that each row of three adjacent cells along
  // x is one contiguous run of memory (the search reads them in that order).
  struct Packed {
    double x, y, z, r;
  };
  std::vector<Packed> packed(n);
  parallel::for_each_block((n + kWorkBlock - 1) / kWorkBlock, [&](std::size_t b) {
    for (std::size_t q = b * kWorkBlock, e = std::min(n, q + kWorkBlock); q < e; ++q) {
      const std::uint32_t a = g.items[q];
      packed[q] = {p.x[a], p.y[a], p.z[a], r[a]};
    }
  });
  const bool any_bonds = !bonded.offset.empty();
  auto search = [&](std::uint32_t a, std::vector<std::uint32_t>& out, auto larger) {
    const double xa = p.x[a], ya = p.y[a], za = p.z[a], ra = r[a];
    const std::int64_t cx = CellGrid::axis_cell(xa, g.x0, g.inv_h, g.nx),
                       cy = CellGrid::axis_cell(ya, g.y0, g.inv_h, g.ny),
                       cz = CellGrid::axis_cell(za, g.z0, g.inv_h, g.nz);
    const std::int64_t x0 = std::max<std::int64_t>(cx - 1, 0), x1 = std::min(cx + 1, g.nx - 1);
    // The nine rows of three cells, as ranges of the item order.
    std::uint32_t row_begin[9], row_end[9];
    int rows = 0;
    std::size_t candidates = 0;
    for (std::int64_t iz = std::max<std::int64_t>(cz - 1, 0); iz <= std::min(cz + 1, g.nz - 1);
         ++iz)
      for (std::int64_t iy = std::max<std::int64_t>(cy - 1, 0); iy <= std::min(cy + 1, g.ny - 1);
           ++iy) {
        const auto row = static_cast<std::size_t>((iz * g.ny + iy) * g.nx);
        row_begin[rows] = g.start[row + static_cast<std::size_t>(x0)];
        row_end[rows] = g.start[row + static_cast<std::size_t>(x1) + 1];
        candidates += row_end[rows] - row_begin[rows];
        ++rows;
      }
    // Room for every candidate, written through a restrict pointer: the stores cannot alias the
    // grid's items, so the loop keeps its pointers in registers.
    const std::size_t first = out.size();
    out.resize(first + candidates);
    std::uint32_t* __restrict dst = out.data() + first;
    const std::uint32_t* __restrict items = g.items.data();
    const Packed* __restrict pk = packed.data();
    std::size_t m = 0;
    for (int w = 0; w < rows; ++w)
      for (std::uint32_t q = row_begin[w]; q < row_end[w]; ++q) {
        const std::uint32_t b = items[q];
        if (!larger(a, b)) continue;
        const Packed& pb = pk[q];
        const double dx = pb.x - xa, dy = pb.y - ya, dz = pb.z - za;
        const double cut = ra + pb.r + skin;
        if (dx * dx + dy * dy + dz * dz >= cut * cut) continue;
        if (any_bonds && is_bonded(bonded, a, b)) continue;
        dst[m++] = b;
      }
    out.resize(first + m);
    if (by_index) std::sort(out.begin() + static_cast<std::ptrdiff_t>(first), out.end());
    else
      std::sort(out.begin() + static_cast<std::ptrdiff_t>(first), out.end(),
                [&](auto u, auto v) { return p.id[u] < p.id[v]; });
    return static_cast<std::uint32_t>(m);
  };
  parallel::for_each_block(nblk, [&](std::size_t blk) {
    auto& out = found[blk];
    for (std::size_t k = blk * 128, e = std::min(n, k + 128); k < e; ++k) {
      if (by_index)
        count[k] = search(static_cast<std::uint32_t>(k), out,
                          [](std::uint32_t a, std::uint32_t b) { return b > a; });
      else
        count[k] = search(by_id[k], out,
                          [&](std::uint32_t a, std::uint32_t b) { return p.id[b] > p.id[a]; });
    }
  });
  std::vector<std::size_t> at(nblk + 1, 0);
  for (std::size_t b = 0; b < nblk; ++b) at[b + 1] = at[b] + found[b].size();
  const std::size_t total = at[nblk];

  out_i.resize(total), out_j.resize(total);
  parallel::for_each_block(nblk, [&](std::size_t blk) {
    std::size_t o = at[blk], q = 0;
    for (std::size_t k = blk * 128, e = std::min(n, k + 128); k < e; ++k) {
      const std::uint32_t a = by_index ? static_cast<std::uint32_t>(k) : by_id[k];
      for (std::uint32_t m = 0; m < count[k]; ++m, ++o, ++q)
        out_i[o] = a, out_j[o] = found[blk][q];
    }
  });
}

/// Makes `fresh` (its i, j set) the list in c: tangential history carried over, the reference
/// positions and the build count.
void install(const Particles& p, bool use_contact_radius, Contacts& fresh, Contacts& c) {
  const std::size_t total = fresh.i.size();
  fresh.dtx.assign(total, 0.0), fresh.dty.assign(total, 0.0), fresh.dtz.assign(total, 0.0);

  // Carry tangential history over by id pair: both lists are ordered by (id_i, id_j), so a
  // merge join finds the survivors in linear time. A list without history (frictionless
  // contacts, the generator's) has nothing to carry.
  const std::size_t no = c.size();
  bool history = false;
  for (std::size_t o = 0; o < no && !history; ++o)
    history = c.dtx[o] != 0.0 || c.dty[o] != 0.0 || c.dtz[o] != 0.0;
  std::size_t o = 0;
  for (std::size_t k = 0; history && k < total && o < no; ++k) {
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
  fresh.history_zero = !history;  // nothing carried: the zeros assigned above
  fresh.builds = c.builds + 1;
  c = std::move(fresh);
}

}  // namespace

void verlet_rebuild(const Particles& p, const Partners& bonded, double skin,
                    bool use_contact_radius, Contacts& c) {
  Contacts fresh;
  grid_pairs(p, bonded, skin, use_contact_radius, fresh.i, fresh.j);
  install(p, use_contact_radius, fresh, c);
}

bool OuterList::covers(const Particles& p, const Contacts& c, double skin,
                       bool use_contact_radius) const {
  const std::size_t n = p.size();
  if (!valid || inner_builds != c.builds || contact_radius != use_contact_radius ||
      ref_x.size() != n || skin_inner_m != skin)
    return false;
  // A pair left out at the build was at least r_i + r_j + skin_outer apart. After an affine
  // shrink G of all positions and displacements of at most d from the affinely moved reference,
  // it is at least G (r_i + r_j + skin_outer) - 2 d apart: beyond the inner cut-off
  // r_i + r_j + skin while 2 d <= G skin_outer - skin - (1 - G) 2 r_max (verlet_needs_rebuild's
  // bound, with the inner skin taken off). A relative 1e-9 is kept back for rounding.
  const double G = affine * c.affine_since_build;
  if (!(G <= 1.0)) return false;
  const avec<double>& r = radii(p, use_contact_radius);
  double rmax = 0;
  for (std::size_t a = 0; a < n; ++a) rmax = std::max(rmax, r[a]);
  const double room =
      0.5 * (G * skin_outer_m - skin - (1.0 - G) * 2.0 * rmax) - 1e-9 * (skin_outer_m + rmax);
  if (room <= 0) return false;
  const std::size_t nblk = (n + kWorkBlock - 1) / kWorkBlock;
  std::vector<double> block_worst(nblk, 0.0);
  parallel::for_each_block(nblk, [&](std::size_t b) {
    const double *__restrict x = p.x.data(), *__restrict y = p.y.data(), *__restrict z = p.z.data();
    const double *__restrict rx = ref_x.data(), *__restrict ry = ref_y.data(),
                 *__restrict rz = ref_z.data();
    const std::size_t a0 = b * kWorkBlock, a1 = std::min(n, a0 + kWorkBlock);
    double worst = 0;
#pragma omp simd reduction(max : worst)
    for (std::size_t a = a0; a < a1; ++a) {
      const double dx = x[a] - G * rx[a], dy = y[a] - G * ry[a], dz = z[a] - G * rz[a];
      const double d2 = dx * dx + dy * dy + dz * dz;
      worst = d2 > worst ? d2 : worst;
    }
    block_worst[b] = worst;
  });
  double worst = 0;
  for (const double w : block_worst) worst = std::max(worst, w);
  return worst <= room * room;
}

void verlet_rebuild(const Particles& p, const Partners& bonded, double skin,
                    bool use_contact_radius, Contacts& c, OuterList& outer) {
  if (outer.covers(p, c, skin, use_contact_radius)) {
    outer.affine *= c.affine_since_build;  // the closing inner list's shrink
  } else {
    outer.skin_inner_m = skin;
    outer.skin_outer_m = outer.skin_factor * skin;
    grid_pairs(p, bonded, outer.skin_outer_m, use_contact_radius, outer.i, outer.j);
    outer.ref_x.assign(p.x.begin(), p.x.end());
    outer.ref_y.assign(p.y.begin(), p.y.end());
    outer.ref_z.assign(p.z.begin(), p.z.end());
    outer.affine = 1.0;
    outer.contact_radius = use_contact_radius;
    ++outer.builds;
  }
  // The inner list: the outer pairs within the inner cut-off, in their order (by id pair), with
  // grid_pairs' own test, so the list is the one a grid search would give.
  const avec<double>& r = radii(p, use_contact_radius);
  const std::size_t no = outer.i.size();
  constexpr std::size_t kBlock = 4096;
  const std::size_t nblk = (no + kBlock - 1) / kBlock;
  std::vector<std::vector<std::uint32_t>> kept(nblk);
  parallel::for_each_block(nblk, [&](std::size_t blk) {
    auto& out = kept[blk];
    for (std::size_t k = blk * kBlock, e = std::min(no, k + kBlock); k < e; ++k) {
      const std::uint32_t a = outer.i[k], b = outer.j[k];
      const double dx = p.x[b] - p.x[a], dy = p.y[b] - p.y[a], dz = p.z[b] - p.z[a];
      const double cut = r[a] + r[b] + skin;
      if (dx * dx + dy * dy + dz * dz < cut * cut) out.push_back(static_cast<std::uint32_t>(k));
    }
  });
  std::vector<std::size_t> at(nblk + 1, 0);
  for (std::size_t b = 0; b < nblk; ++b) at[b + 1] = at[b] + kept[b].size();
  Contacts fresh;
  fresh.i.resize(at[nblk]), fresh.j.resize(at[nblk]);
  parallel::for_each_block(nblk, [&](std::size_t blk) {
    std::size_t o = at[blk];
    for (const std::uint32_t k : kept[blk]) fresh.i[o] = outer.i[k], fresh.j[o++] = outer.j[k];
  });
  install(p, use_contact_radius, fresh, c);
  outer.inner_builds = c.builds;
  outer.valid = true;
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
