#include "quasi_static/layout.hpp"

#include <algorithm>
#include <numeric>

#include "quasi_static/petsc_env.hpp"

namespace flexdem::quasi_static {

Layout slab_layout(const std::vector<double>& x) { return slab_layout(x, mpi_rank(), mpi_size()); }

Layout slab_layout(const std::vector<double>& x, int rank, int ranks) {
  const std::size_t n = x.size();
  Layout l;
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  // Sorted by x, ties by storage index: the same order on every rank.
  std::stable_sort(order.begin(), order.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return x[a] < x[b]; });
  l.global.resize(n);
  for (std::size_t g = 0; g < n; ++g) l.global[order[g]] = static_cast<std::uint32_t>(g);
  l.rank_begin.resize(ranks + 1);
  for (int r = 0; r <= ranks; ++r)
    l.rank_begin[r] = static_cast<std::uint32_t>(n * static_cast<std::size_t>(r) / ranks);
  l.row_begin = l.rank_begin[rank], l.row_end = l.rank_begin[rank + 1];
  l.owned.assign(n, 0);
  for (std::uint32_t g = l.row_begin; g < l.row_end; ++g) {
    l.local.push_back(order[g]);
    l.owned[order[g]] = 1;
  }
  return l;
}

}  // namespace flexdem::quasi_static
