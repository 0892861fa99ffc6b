#pragma once
// Storage order for memory locality. Laws read both particles of a pair; when particles that are
// close in space are also close in memory, those reads hit the cache. A Morton (Z-order) curve
// over cubic cells keeps neighbours within a few cache lines in every direction, where sorting by
// one coordinate keeps them close only along it.
#include <cstddef>
#include <vector>

#include "core/vec3.hpp"

namespace flexdem {

/// Indices of `pos` in Morton order of the cells of edge `cell_m` (ties keep input order).
std::vector<std::size_t> morton_order(const std::vector<Vec3>& pos, double cell_m);

}  // namespace flexdem
