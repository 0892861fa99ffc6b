// The one partition of rows over the thread team (quasi_static/row_blocks.hpp): every item lands
// in the block of each of its ends among the rows, once per block, in the order given, and an
// end outside the rows (a ghost) puts it nowhere.
#include <gtest/gtest.h>

#include <vector>

#include "core/parallel.hpp"
#include "quasi_static/row_blocks.hpp"

namespace {

namespace qs = flexdem::quasi_static;

TEST(RowBlocks, items_land_in_the_blocks_of_their_ends_in_their_order) {
  flexdem::parallel::ScopedThreads team(2);  // up to 8 blocks
  const std::size_t rows = 5 * qs::RowBlocks::kMinRowsPerBlock;
  struct Item {
    std::uint32_t a, b;
  };
  const std::uint32_t far = qs::RowBlocks::kNoRow;
  const std::vector<Item> items = {{0, 1}, {10, 3 * 2048 + 5}, {4 * 2048, far}, {far, 2}, {7000, 7001}};
  const qs::RowBlocks B = qs::RowBlocks::make(rows, [&](auto&& emit) {
    for (std::uint32_t k = 0; k < items.size(); ++k) emit(k, items[k].a, items[k].b);
  });
  ASSERT_EQ(B.blocks(), 5u);
  EXPECT_EQ(B.rows_per_block, 2048u);
  auto block_items = [&](std::size_t b) {
    return std::vector<std::uint32_t>(B.items.begin() + B.start[b], B.items.begin() + B.start[b + 1]);
  };
  EXPECT_EQ(block_items(0), (std::vector<std::uint32_t>{0, 1, 3}));
  EXPECT_EQ(block_items(1), (std::vector<std::uint32_t>{}));
  EXPECT_EQ(block_items(2), (std::vector<std::uint32_t>{}));
  EXPECT_EQ(block_items(3), (std::vector<std::uint32_t>{1, 4}));
  EXPECT_EQ(block_items(4), (std::vector<std::uint32_t>{2}));
  EXPECT_EQ(B.end_row(4, rows), rows);
}

TEST(RowBlocks, few_rows_make_one_block_whatever_the_team) {
  flexdem::parallel::ScopedThreads team(3);
  const qs::RowBlocks B = qs::RowBlocks::make(100, [&](auto&& emit) { emit(0, 99, 0); });
  ASSERT_EQ(B.blocks(), 1u);
  EXPECT_EQ(B.items, (std::vector<std::uint32_t>{0}));
  EXPECT_EQ(B.end_row(0, 100), 100u);
}

}  // namespace
