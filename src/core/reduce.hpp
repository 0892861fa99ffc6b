#pragma once
// Deterministic parallel reductions. The index range is cut into fixed blocks whose size does not
// depend on the thread count; each block is summed serially in index order and the block sums are
// added serially in block order. The result is therefore bit-identical for any number of threads
// (no floating-point atomics, no thread-dependent partial sums).
#include <array>
#include <cstddef>
#include <vector>

#include "core/parallel.hpp"

namespace flexdem {

inline constexpr std::size_t kReduceBlock = 1024;

/// Sums K components of f(i, acc) over i in [0, n). f adds its contribution into acc[0..K).
template <std::size_t K, class F>
std::array<double, K> deterministic_sum(std::size_t n, F&& f) {
  const std::size_t nb = (n + kReduceBlock - 1) / kReduceBlock;
  std::vector<std::array<double, K>> partial(nb);
  parallel::for_each_block(nb, [&](std::size_t b) {
    std::array<double, K> acc{};
    const std::size_t end = (b + 1) * kReduceBlock < n ? (b + 1) * kReduceBlock : n;
    for (std::size_t i = b * kReduceBlock; i < end; ++i) f(i, acc);
    partial[b] = acc;
  });
  std::array<double, K> total{};
  for (const auto& p : partial)
    for (std::size_t k = 0; k < K; ++k) total[k] += p[k];
  return total;
}

}  // namespace flexdem
