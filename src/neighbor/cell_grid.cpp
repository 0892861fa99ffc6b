#include "neighbor/cell_grid.hpp"

#include <cmath>
#include <limits>

namespace flexdem {

CellGrid make_cell_grid(const Particles& p, double h) {
  const std::size_t n = p.size();
  double lo[3] = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                  std::numeric_limits<double>::max()};
  double hi[3] = {-lo[0], -lo[0], -lo[0]};
  for (std::size_t a = 0; a < n; ++a) {
    lo[0] = std::min(lo[0], p.x[a]), hi[0] = std::max(hi[0], p.x[a]);
    lo[1] = std::min(lo[1], p.y[a]), hi[1] = std::max(hi[1], p.y[a]);
    lo[2] = std::min(lo[2], p.z[a]), hi[2] = std::max(hi[2], p.z[a]);
  }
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

}  // namespace flexdem
