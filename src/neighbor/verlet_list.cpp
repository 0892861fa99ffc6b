#include "neighbor/verlet_list.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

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

/// Uniform grid over the particles' bounding box.
struct CellGrid {
  double x0, y0, z0, inv_h;
  std::int64_t nx, ny, nz;
  std::vector<std::uint32_t> start;  // [n_cells + 1]
  std::vector<std::uint32_t> items;  // particle indices grouped by cell
  std::int64_t cell_of(double x, double y, double z) const {
    auto c = [&](double v, double v0, std::int64_t n) {
      auto k = static_cast<std::int64_t>((v - v0) * inv_h);
      return std::clamp<std::int64_t>(k, 0, n - 1);
    };
    return (c(z, z0, nz) * ny + c(y, y0, ny)) * nx + c(x, x0, nx);
  }
};

CellGrid make_grid(const Particles& p, const avec<double>& r, double skin) {
  const std::size_t n = p.size();
  double lo[3] = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                  std::numeric_limits<double>::max()};
  double hi[3] = {-lo[0], -lo[0], -lo[0]};
  double rmax = 0;
  for (std::size_t a = 0; a < n; ++a) {
    lo[0] = std::min(lo[0], p.x[a]), hi[0] = std::max(hi[0], p.x[a]);
    lo[1] = std::min(lo[1], p.y[a]), hi[1] = std::max(hi[1], p.y[a]);
    lo[2] = std::min(lo[2], p.z[a]), hi[2] = std::max(hi[2], p.z[a]);
    rmax = std::max(rmax, r[a]);
  }
  // Any candidate pair is closer than 2 rmax + skin, so neighbours lie in adjacent cells.
  double h = 2.0 * rmax + skin;
  auto count = [&](double hh) {
    double c = 1;
    for (int d = 0; d < 3; ++d) c *= std::floor((hi[d] - lo[d]) / hh) + 1;
    return c;
  };
  // Cap the grid at ~4 cells per particle for dilute systems (cells bigger than needed are fine).
  while (count(h) > 4.0 * static_cast<double>(n) + 64) h *= 1.25;
  CellGrid g;
  g.x0 = lo[0], g.y0 = lo[1], g.z0 = lo[2], g.inv_h = 1.0 / h;
  g.nx = static_cast<std::int64_t>(std::floor((hi[0] - lo[0]) / h)) + 1;
  g.ny = static_cast<std::int64_t>(std::floor((hi[1] - lo[1]) / h)) + 1;
  g.nz = static_cast<std::int64_t>(std::floor((hi[2] - lo[2]) / h)) + 1;
  const auto nc = static_cast<std::size_t>(g.nx * g.ny * g.nz);
  g.start.assign(nc + 1, 0);
  std::vector<std::uint32_t> cell(n);
  for (std::size_t a = 0; a < n; ++a) {
    cell[a] = static_cast<std::uint32_t>(g.cell_of(p.x[a], p.y[a], p.z[a]));
    ++g.start[cell[a] + 1];
  }
  for (std::size_t c = 0; c < nc; ++c) g.start[c + 1] += g.start[c];
  g.items.resize(n);
  std::vector<std::uint32_t> fill(g.start.begin(), g.start.end() - 1);
  for (std::size_t a = 0; a < n; ++a) g.items[fill[cell[a]]++] = static_cast<std::uint32_t>(a);
  return g;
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
  double worst = 0;
  const double *__restrict x = p.x.data(), *__restrict y = p.y.data(), *__restrict z = p.z.data();
  const double *__restrict rx = c.ref_x.data(), *__restrict ry = c.ref_y.data(),
               *__restrict rz = c.ref_z.data();
#pragma omp parallel for simd reduction(max : worst) schedule(static)
  for (std::size_t a = 0; a < n; ++a) {
    const double dx = x[a] - rx[a], dy = y[a] - ry[a], dz = z[a] - rz[a];
    const double d2 = dx * dx + dy * dy + dz * dz;
    worst = d2 > worst ? d2 : worst;
  }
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
#pragma omp parallel for schedule(dynamic, 128)
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t a = by_id[k];
    const std::int64_t ida = p.id[a];
    const double xa = p.x[a], ya = p.y[a], za = p.z[a], ra = r[a];
    const auto cx = static_cast<std::int64_t>(std::clamp<std::int64_t>(
        static_cast<std::int64_t>((xa - g.x0) * g.inv_h), 0, g.nx - 1));
    const auto cy = static_cast<std::int64_t>(std::clamp<std::int64_t>(
        static_cast<std::int64_t>((ya - g.y0) * g.inv_h), 0, g.ny - 1));
    const auto cz = static_cast<std::int64_t>(std::clamp<std::int64_t>(
        static_cast<std::int64_t>((za - g.z0) * g.inv_h), 0, g.nz - 1));
    auto& out = nbrs[k];
    for (std::int64_t iz = std::max<std::int64_t>(cz - 1, 0); iz <= std::min(cz + 1, g.nz - 1); ++iz)
      for (std::int64_t iy = std::max<std::int64_t>(cy - 1, 0); iy <= std::min(cy + 1, g.ny - 1);
           ++iy)
        for (std::int64_t ix = std::max<std::int64_t>(cx - 1, 0);
             ix <= std::min(cx + 1, g.nx - 1); ++ix) {
          const auto cell = static_cast<std::size_t>((iz * g.ny + iy) * g.nx + ix);
          for (std::uint32_t q = g.start[cell]; q < g.start[cell + 1]; ++q) {
            const std::uint32_t b = g.items[q];
            if (p.id[b] <= ida) continue;
            const double dx = p.x[b] - xa, dy = p.y[b] - ya, dz = p.z[b] - za;
            const double cut = ra + r[b] + skin;
            if (dx * dx + dy * dy + dz * dz >= cut * cut) continue;
            if (is_bonded(bonded, a, b)) continue;
            out.push_back(b);
          }
        }
    std::sort(out.begin(), out.end(), [&](auto u, auto v) { return p.id[u] < p.id[v]; });
  }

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
