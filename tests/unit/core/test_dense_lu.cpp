// The small dense solve (core/dense_lu.hpp): partial pivoting at any column, the same answer as
// elimination on the augmented matrix, and a singular matrix reported instead of solved.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/dense_lu.hpp"

namespace {

std::vector<double> residual(const std::vector<double>& A, const std::vector<double>& x,
                             const std::vector<double>& b) {
  const std::size_t m = b.size();
  std::vector<double> r(m);
  for (std::size_t i = 0; i < m; ++i) {
    r[i] = -b[i];
    for (std::size_t k = 0; k < m; ++k) r[i] += A[i * m + k] * x[k];
  }
  return r;
}

// Column 1 needs a row swap after column 0 has been eliminated: the multipliers of column 0
// must meet the rows they were made for.
TEST(DenseLU, a_pivot_after_the_first_column_still_solves_the_system) {
  const std::vector<double> A = {4, 1, 2, 2, 0.5, 3, 1, 3, 1};
  const std::vector<double> b = {1, 2, 3};
  flexdem::DenseLU lu;
  ASSERT_TRUE(lu.factor(A, 3));
  std::vector<double> x = b;
  lu.solve(x);
  for (double r : residual(A, x, b)) EXPECT_NEAR(r, 0.0, 1e-14);
  // x = (-15/44, 19/22, 3/4) by hand.
  EXPECT_NEAR(x[0], -15.0 / 44.0, 1e-15);
  EXPECT_NEAR(x[1], 19.0 / 22.0, 1e-15);
  EXPECT_NEAR(x[2], 0.75, 1e-15);
}

TEST(DenseLU, matrices_that_pivot_at_every_column_are_solved_to_rounding) {
  // A deterministic sequence of 8 x 8 matrices with their largest entries below the diagonal.
  unsigned state = 12345;
  auto next = [&] {
    state = state * 1103515245u + 12345u;
    return static_cast<double>((state >> 8) % 2001) / 1000.0 - 1.0;
  };
  for (int trial = 0; trial < 50; ++trial) {
    constexpr std::size_t m = 8;
    std::vector<double> A(m * m), b(m);
    for (std::size_t i = 0; i < m; ++i) {
      b[i] = next();
      for (std::size_t k = 0; k < m; ++k) A[i * m + k] = next() + (i == m - 1 - k ? 3.0 : 0.0);
    }
    flexdem::DenseLU lu;
    ASSERT_TRUE(lu.factor(A, m));
    std::vector<double> x = b;
    lu.solve(x);
    for (double r : residual(A, x, b)) EXPECT_NEAR(r, 0.0, 1e-12) << "trial " << trial;
  }
}

TEST(DenseLU, a_singular_matrix_is_reported_not_solved) {
  const double A[3][3] = {{1, 2, 3}, {2, 4, 6}, {1, 0, 1}};
  const double b[3] = {1, 1, 1};
  double x[3];
  EXPECT_FALSE(flexdem::dense_solve<3>(A, b, x));
}

TEST(DenseLU, the_fixed_size_solve_leaves_its_inputs_and_solves_a_spd_system) {
  const double A[2][2] = {{4, 1}, {1, 3}};
  const double b[2] = {1, 2};
  double x[2];
  ASSERT_TRUE(flexdem::dense_solve<2>(A, b, x));
  EXPECT_NEAR(x[0], 1.0 / 11.0, 1e-16);
  EXPECT_NEAR(x[1], 7.0 / 11.0, 1e-16);
  EXPECT_EQ(A[0][1], 1.0);
  EXPECT_EQ(b[1], 2.0);
}

}  // namespace
