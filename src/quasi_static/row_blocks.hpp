#pragma once
// The static solver's one partition of work over the thread team (core/parallel.hpp): a rank's
// rows cut into blocks of consecutive rows, and each block's items (the pairs with an end in
// it). A block sums into its own rows the terms of its items in their given order, so each row
// gets the terms of one serial pass in the same order whatever the blocks: the same bits for
// any number of threads. An item with its two ends in two blocks is done in both. Rows are
// ordered along x, so those are the pairs across a block's faces, about (mean |dx| of a pair) /
// (the block's length) of them: hence few blocks, four per thread for the balance, of no fewer
// than kMinRowsPerBlock rows (2,048 rows of the 10^6 bench beam are about a diameter of its
// length). Used by the evaluation (system.cpp) and the matrix-free product (pair_operator.cpp).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/parallel.hpp"

namespace flexdem::quasi_static {

struct RowBlocks {
  static constexpr std::size_t kMinRowsPerBlock = 2048;
  static constexpr std::uint32_t kNoRow = 0xffffffffu;  // an end that is not one of the rows
  std::size_t rows_per_block = 1;
  std::vector<std::uint32_t> start;  // [blocks + 1] into items
  std::vector<std::uint32_t> items;  // each block's items, in the order they were given

  std::size_t blocks() const { return start.size() - 1; }
  /// The rows [r0, r1) of block b among `rows`.
  std::size_t first_row(std::size_t b) const { return b * rows_per_block; }
  std::size_t end_row(std::size_t b, std::size_t rows) const {
    return std::min(rows, (b + 1) * rows_per_block);
  }

  /// The blocks of `rows` rows. `each(emit)` calls emit(item, row_a, row_b) for every item in
  /// order, with kNoRow (or any row >= rows) for an end that is not one of the rows; it is
  /// called twice.
  template <class Each>
  static RowBlocks make(std::size_t rows, Each&& each) {
    RowBlocks B;
    const std::size_t nb = std::clamp<std::size_t>(rows / kMinRowsPerBlock, 1,
                                                   4 * static_cast<std::size_t>(parallel::threads()));
    B.rows_per_block = std::max<std::size_t>((rows + nb - 1) / nb, 1);
    B.start.assign(nb + 1, 0);
    auto blocks_of = [&](std::uint32_t a, std::uint32_t b, std::size_t (&bk)[2]) {
      int m = 0;
      if (a < rows) bk[m++] = a / B.rows_per_block;
      if (b < rows && (m == 0 || bk[0] != b / B.rows_per_block)) bk[m++] = b / B.rows_per_block;
      return m;
    };
    each([&](std::uint32_t, std::uint32_t a, std::uint32_t b) {
      std::size_t bk[2];
      const int m = blocks_of(a, b, bk);
      for (int e = 0; e < m; ++e) ++B.start[bk[e] + 1];
    });
    for (std::size_t q = 0; q < nb; ++q) B.start[q + 1] += B.start[q];
    B.items.assign(B.start[nb], 0);
    std::vector<std::uint32_t> fill(B.start.begin(), B.start.end() - 1);
    each([&](std::uint32_t item, std::uint32_t a, std::uint32_t b) {
      std::size_t bk[2];
      const int m = blocks_of(a, b, bk);
      for (int e = 0; e < m; ++e) B.items[fill[bk[e]]++] = item;
    });
    return B;
  }
};

}  // namespace flexdem::quasi_static
