#include "specimen/placement.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include <fmt/format.h>

#include "core/spatial_order.hpp"

namespace flexdem::specimen {

void place_random(const std::vector<double>& d, double shell, const std::array<double, 3>& box,
                  double density, std::mt19937_64& rng, Particles& out, int max_tries) {
  const std::size_t n = d.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  // Largest first: big spheres are the hard ones to fit; ties keep input order (stable).
  std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return d[a] > d[b]; });
  const double rc_max = 0.5 * d[order.front()] + shell;
  const double h = 2.0 * rc_max;  // a cell holds candidates within one contact diameter
  std::array<std::int64_t, 3> nc{};
  for (int k = 0; k < 3; ++k) nc[k] = std::max<std::int64_t>(1, static_cast<std::int64_t>(box[k] / h));
  std::vector<std::vector<std::uint32_t>> cells(static_cast<std::size_t>(nc[0] * nc[1] * nc[2]));
  auto cell_of = [&](double v, int k) {
    const auto c = static_cast<std::int64_t>((v + 0.5 * box[k]) / box[k] * static_cast<double>(nc[k]));
    return std::clamp<std::int64_t>(c, 0, nc[k] - 1);
  };
  std::vector<Vec3> pos;
  std::vector<double> rc;
  pos.reserve(n), rc.reserve(n);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (std::size_t q = 0; q < n; ++q) {
    const double r = 0.5 * d[order[q]], rcq = r + shell;
    bool placed = false;
    for (int t = 0; t < max_tries && !placed; ++t) {
      Vec3 x{(uni(rng) - 0.5) * (box[0] - 2 * r), (uni(rng) - 0.5) * (box[1] - 2 * r),
             (uni(rng) - 0.5) * (box[2] - 2 * r)};
      const std::int64_t cx = cell_of(x.x, 0), cy = cell_of(x.y, 1), cz = cell_of(x.z, 2);
      bool ok = true;
      for (std::int64_t iz = std::max<std::int64_t>(0, cz - 1); ok && iz <= std::min(nc[2] - 1, cz + 1); ++iz)
        for (std::int64_t iy = std::max<std::int64_t>(0, cy - 1); ok && iy <= std::min(nc[1] - 1, cy + 1); ++iy)
          for (std::int64_t ix = std::max<std::int64_t>(0, cx - 1); ok && ix <= std::min(nc[0] - 1, cx + 1); ++ix)
            for (std::uint32_t o : cells[static_cast<std::size_t>((iz * nc[1] + iy) * nc[0] + ix)]) {
              const Vec3 dd = pos[o] - x;
              const double lim = rc[o] + rcq;
              if (dot(dd, dd) < lim * lim) {
                ok = false;
                break;
              }
            }
      if (!ok) continue;
      cells[static_cast<std::size_t>((cz * nc[1] + cy) * nc[0] + cx)].push_back(
          static_cast<std::uint32_t>(pos.size()));
      pos.push_back(x);
      rc.push_back(rcq);
      placed = true;
    }
    if (!placed)
      throw std::runtime_error(fmt::format(
          "placement: particle {} of {} (diameter {:.4g} m) found no free spot in {} tries; the "
          "initial box is too full (raise specimen.initial_box_ratio)",
          q + 1, n, d[order[q]], max_tries));
  }
  // Ids and storage follow a Morton curve over cells of one contact diameter, so that neighbours
  // in space are neighbours in memory (and bonds, sorted by id, visit memory in order); the
  // compression that follows is affine and keeps this order spatially coherent.
  const std::vector<std::size_t> zorder = morton_order(pos, h);
  out.reserve(out.size() + n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t q = zorder[k];
    const double r = 0.5 * d[order[q]];
    out.add(static_cast<std::int64_t>(k), pos[q], r, r + shell, density);
  }
}

}  // namespace flexdem::specimen
