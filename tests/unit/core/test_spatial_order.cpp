// Morton (Z-order) storage order (core/spatial_order.hpp): the eight cells of a 2x2x2 block come
// in Z order, x fastest, and points in one cell keep their input order.
#include <gtest/gtest.h>

#include "core/spatial_order.hpp"

namespace {

TEST(SpatialOrder, morton_order_visits_a_2x2x2_block_x_fastest_then_y_then_z) {
  std::vector<flexdem::Vec3> pos;
  // Input in reverse Z order: cell (x, y, z) has Morton index x + 2y + 4z.
  for (int k = 7; k >= 0; --k)
    pos.push_back({0.5 + (k & 1), 0.5 + ((k >> 1) & 1), 0.5 + ((k >> 2) & 1)});
  const auto order = flexdem::morton_order(pos, 1.0);
  ASSERT_EQ(order.size(), 8u);
  for (std::size_t k = 0; k < 8; ++k) EXPECT_EQ(order[k], 7 - k);
}

TEST(SpatialOrder, points_sharing_a_cell_keep_their_input_order) {
  const std::vector<flexdem::Vec3> pos = {{3.2, 0.1, 0.1}, {0.2, 0.1, 0.1}, {3.7, 0.9, 0.9},
                                          {0.8, 0.5, 0.5}};
  const auto order = flexdem::morton_order(pos, 1.0);
  EXPECT_EQ(order, (std::vector<std::size_t>{1, 3, 0, 2}));
}

}  // namespace
