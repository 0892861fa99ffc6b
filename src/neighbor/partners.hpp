#pragma once
// Per-particle lists of pair entries, in CSR form, sorted by partner id. The gather stage sums a
// particle's pair loads in this order, so the sum never depends on storage order or on when the
// neighbour list was rebuilt (ARCHITECTURE.md, "Determinism").
#include <cstdint>
#include <vector>

#include "core/aligned.hpp"

namespace flexdem {

struct Partners {
  std::vector<std::uint32_t> offset;  // [n_particles + 1]
  std::vector<std::uint32_t> entry;   // [2 n_pairs]: 2*pair + side (side 0: particle is i, 1: j)
  std::vector<std::uint32_t> partner; // [2 n_pairs]: storage index of the other particle
};

/// Builds the partner lists of pairs (i[k], j[k]), k < n_pairs, over n particles with ids `id`.
Partners build_partners(std::size_t n_particles, const avec<std::uint32_t>& i,
                        const avec<std::uint32_t>& j, const std::vector<std::int64_t>& id);

}  // namespace flexdem
