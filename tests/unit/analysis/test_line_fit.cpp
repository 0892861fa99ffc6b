// The least-squares line of the virtual tests' moduli (analysis/line_fit.hpp): exact on points on
// a line, the textbook slope, r2 and standard error on scattered points, and nothing fitted from
// fewer than three.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "analysis/line_fit.hpp"

namespace flexdem {
namespace {

TEST(LineFit, points_on_a_line_give_that_line_with_r2_one_and_no_error) {
  const std::vector<double> x = {1, 2, 3, 4, 5};
  std::vector<double> y;
  for (double v : x) y.push_back(2.5 * v - 1.0);
  const LineFit f = fit_line(x, y);
  EXPECT_EQ(f.n, 5u);
  EXPECT_DOUBLE_EQ(f.slope, 2.5);
  EXPECT_DOUBLE_EQ(f.intercept, -1.0);
  EXPECT_DOUBLE_EQ(f.r2, 1.0);
  EXPECT_NEAR(f.slope_std_err, 0.0, 1e-15);
}

TEST(LineFit, scattered_points_give_the_textbook_slope_r2_and_standard_error) {
  // x = 0..3, y = 0, 2, 1, 3: Sxx = 5, Sxy = 4, Syy = 5, slope 0.8, intercept 0.3,
  // SSE = Syy - Sxy^2 / Sxx = 1.8, r2 = 1 - 1.8 / 5 = 0.64, se = sqrt(1.8 / 2 / 5).
  const LineFit f = fit_line({0, 1, 2, 3}, {0, 2, 1, 3});
  EXPECT_DOUBLE_EQ(f.slope, 0.8);
  EXPECT_DOUBLE_EQ(f.intercept, 0.3);
  EXPECT_NEAR(f.r2, 0.64, 1e-15);
  EXPECT_NEAR(f.slope_std_err, std::sqrt(0.18), 1e-15);
}

TEST(LineFit, fewer_than_three_points_fit_nothing) {
  const LineFit f = fit_line({0, 1}, {0, 1});
  EXPECT_EQ(f.n, 2u);
  EXPECT_EQ(f.slope, 0.0);
  EXPECT_EQ(f.r2, 0.0);
}

}  // namespace
}  // namespace flexdem
