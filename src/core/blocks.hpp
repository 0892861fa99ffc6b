#pragma once
// Fixed-size work blocks. Every parallel loop over particles or pairs is cut into blocks whose
// boundaries do not depend on the thread count, so each element always runs through the same code
// path (vector body or scalar tail) and results are bit-identical for any thread count.
#include <algorithm>
#include <cstddef>
#include <utility>

#include "core/parallel.hpp"

namespace flexdem {

inline constexpr std::size_t kWorkBlock = 256;
/// Pairs (bonds, contacts) per block of the pair stages (step/bond_stage.hpp, contact_stage.hpp).
inline constexpr std::size_t kPairBlock = 256;

/// Calls f(begin, end) for each block of `block` elements of [0, n), blocks handed out over the
/// thread team.
template <class F>
void for_blocks(std::size_t n, std::size_t block, F&& f) {
  const std::size_t nb = (n + block - 1) / block;
  parallel::for_each_block(nb, [&](std::size_t b) { f(b * block, std::min(n, (b + 1) * block)); });
}

/// for_blocks with the engine's block size kWorkBlock.
template <class F>
void for_blocks(std::size_t n, F&& f) {
  for_blocks(n, kWorkBlock, std::forward<F>(f));
}

}  // namespace flexdem
