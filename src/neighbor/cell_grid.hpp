#pragma once
// Uniform cell list over the particles' bounding box (spec-free engineering). With cells at least
// as wide as the largest distance asked for, every pair closer than that lies in the same or an
// adjacent cell, so a search visits 27 cells instead of all particles. Used by the Verlet list
// (cells of 2 r_max + skin) and the radial distribution function (cells of r_max,
// analysis/structure.hpp).
#include <algorithm>
#include <cstdint>
#include <vector>

#include "core/particles.hpp"

namespace flexdem {

struct CellGrid {
  double x0, y0, z0, inv_h;
  std::int64_t nx, ny, nz;
  std::vector<std::uint32_t> start;  // [n_cells + 1]
  std::vector<std::uint32_t> items;  // particle indices grouped by cell, in storage order
  /// Cell index along one axis; points outside the bounding box go to the edge cells.
  static std::int64_t axis_cell(double v, double v0, double inv_h, std::int64_t n) {
    return std::clamp<std::int64_t>(static_cast<std::int64_t>((v - v0) * inv_h), 0, n - 1);
  }
  std::int64_t cell_of(double x, double y, double z) const {
    return (axis_cell(z, z0, inv_h, nz) * ny + axis_cell(y, y0, inv_h, ny)) * nx +
           axis_cell(x, x0, inv_h, nx);
  }
  /// Calls f(b) for every particle b in the cell of (x, y, z) and its 26 neighbours, cell by cell
  /// in increasing z, y, x (the point's own particle included).
  template <class F>
  void for_each_near(double x, double y, double z, F&& f) const {
    const std::int64_t cx = axis_cell(x, x0, inv_h, nx), cy = axis_cell(y, y0, inv_h, ny),
                       cz = axis_cell(z, z0, inv_h, nz);
    for (std::int64_t iz = std::max<std::int64_t>(cz - 1, 0); iz <= std::min(cz + 1, nz - 1); ++iz)
      for (std::int64_t iy = std::max<std::int64_t>(cy - 1, 0); iy <= std::min(cy + 1, ny - 1);
           ++iy)
        for (std::int64_t ix = std::max<std::int64_t>(cx - 1, 0); ix <= std::min(cx + 1, nx - 1);
             ++ix) {
          const auto cell = static_cast<std::size_t>((iz * ny + iy) * nx + ix);
          for (std::uint32_t q = start[cell]; q < start[cell + 1]; ++q) f(items[q]);
        }
  }
};

/// Grid of cubic cells of edge at least `edge_m` (> 0) over the bounding box of the centres. For
/// dilute systems the edge grows until there are at most about 4 cells per particle (cells
/// bigger than asked for are fine).
CellGrid make_cell_grid(const Particles& p, double edge_m);

}  // namespace flexdem
