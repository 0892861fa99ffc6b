#include "core/spatial_order.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

namespace flexdem {

namespace {

// Spreads the low 21 bits of v so that two zero bits follow each (the Z-order interleave).
std::uint64_t spread3(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

}  // namespace

std::vector<std::size_t> morton_order(const std::vector<Vec3>& pos, double cell_m) {
  const std::size_t n = pos.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  if (n == 0 || !(cell_m > 0)) return order;
  Vec3 lo = pos[0];
  for (const Vec3& p : pos) lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
  std::vector<std::uint64_t> key(n);
  auto cell = [&](double v, double v0) {
    return static_cast<std::uint64_t>(std::min(2097151.0, std::floor((v - v0) / cell_m)));
  };
  for (std::size_t k = 0; k < n; ++k)
    key[k] = spread3(cell(pos[k].x, lo.x)) | spread3(cell(pos[k].y, lo.y)) << 1 |
             spread3(cell(pos[k].z, lo.z)) << 2;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return key[a] < key[b]; });
  return order;
}

}  // namespace flexdem
