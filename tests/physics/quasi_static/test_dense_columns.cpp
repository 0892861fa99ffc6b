// The support update's columns of W (quasi_static/dense_columns.hpp): y += W g as the sum of
// g_c times each column, the columns read back as stored, the same bits on any number of threads.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "core/parallel.hpp"
#include "quasi_static/dense_columns.hpp"

namespace flexdem {
namespace {

namespace qs = quasi_static;

// Seven columns (two panels, the second with one lane unused) over 10,007 rows: more rows than
// one task takes, and a count that is not a multiple of it.
struct Sample {
  static constexpr std::size_t rows = 10'007, cols = 7;
  std::vector<std::vector<double>> w;
  std::vector<double> g, y0;
  qs::DenseColumns W{rows};
  Sample() {
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    w.assign(cols, std::vector<double>(rows));
    for (auto& c : w)
      for (double& v : c) v = u(rng);
    for (std::size_t c = 0; c < cols; ++c) EXPECT_EQ(W.add(w[c].data()), c);
    g.resize(cols);
    for (double& v : g) v = u(rng);
    y0.resize(rows);
    for (double& v : y0) v = u(rng);
  }
};

TEST(QuasiStaticDenseColumns, product_adds_each_column_times_its_factor) {
  const Sample s;
  ASSERT_EQ(s.W.columns(), Sample::cols);
  for (std::size_t c = 0; c < Sample::cols; ++c)
    for (std::size_t i = 0; i < Sample::rows; i += 997) EXPECT_EQ(s.W.at(c, i), s.w[c][i]);
  std::vector<double> y = s.y0;
  s.W.add_product(s.g, y.data());
  double worst = 0;
  for (std::size_t i = 0; i < Sample::rows; ++i) {
    double ref = s.y0[i];
    for (std::size_t c = 0; c < Sample::cols; ++c) ref += s.g[c] * s.w[c][i];
    worst = std::max(worst, std::abs(y[i] - ref));
  }
  EXPECT_LT(worst, 1e-14);
}

TEST(QuasiStaticDenseColumns, zero_factors_leave_y_and_skip_their_panel) {
  const Sample s;
  std::vector<double> g(Sample::cols, 0.0);
  std::vector<double> y = s.y0;
  s.W.add_product(g, y.data());
  EXPECT_EQ(y, s.y0);
  // Only the second panel's columns (4..6): the first panel's values play no part, not even as
  // 0 * value (a NaN there stays out).
  qs::DenseColumns W(3);
  const double nan = std::nan(""), one[3] = {1, 2, 3}, bad[3] = {nan, nan, nan};
  for (int c = 0; c < 4; ++c) W.add(bad);
  W.add(one);
  std::vector<double> z = {10, 20, 30};
  W.add_product({0, 0, 0, 0, 2.0}, z.data());
  EXPECT_EQ(z, (std::vector<double>{12, 24, 36}));
  EXPECT_THROW(W.add_product({1.0}, z.data()), std::logic_error);
}

TEST(QuasiStaticDenseColumns, has_the_same_bits_on_any_number_of_threads) {
  const Sample s;
  std::vector<std::vector<double>> runs;
  for (int t = 1; t <= 3; ++t) {
    const parallel::ScopedThreads team(t);
    std::vector<double> y = s.y0;
    s.W.add_product(s.g, y.data());
    runs.push_back(y);
  }
  EXPECT_EQ(runs[1], runs[0]);
  EXPECT_EQ(runs[2], runs[0]);
}

}  // namespace
}  // namespace flexdem
