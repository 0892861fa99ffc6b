// The Woodbury support update (quasi_static/support_update.hpp) on a small dense system: with
// M = K_0^-1 and the springs' changes since K_0, the corrected M b is P^-1 b for
// P = K_0 + sum_c u_c d_c u_c^T, whether a contact stiffened, appeared or opened; columns of W
// are made once per K_0.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/dense_lu.hpp"
#include "quasi_static/support_update.hpp"

namespace {

namespace qs = flexdem::quasi_static;
constexpr std::size_t kN = 18;  // three particles

// M as the dense inverse of K0; the columns of W as [kN] vectors.
struct DensePolicy {
  using Handle = std::vector<double>;
  using Col = qs::SupportColumn<Handle>;
  using Cols = std::vector<const Col*>;
  const flexdem::DenseLU* K0 = nullptr;
  int made = 0;
  void clear() {}
  void make(Col& c) {
    c.w.assign(kN, 0.0);
    for (int k = 0; k < 3; ++k) c.w[6 * c.i + k] = c.n[k];
    K0->solve(c.w);
    ++made;
  }
  void dots(const Cols& cols, const std::vector<double>& y, std::vector<double>& out) const {
    out.resize(cols.size());
    for (std::size_t r = 0; r < cols.size(); ++r) {
      const double* yi = &y[6 * cols[r]->i];
      out[r] = cols[r]->n[0] * yi[0] + cols[r]->n[1] * yi[1] + cols[r]->n[2] * yi[2];
    }
  }
  void column_dots(const Cols& cols, const Col& c, std::vector<double>& out) const { dots(cols, c.w, out); }
  void add(const Cols& cols, const std::vector<double>& g, std::vector<double>& y) const {
    for (std::size_t r = 0; r < cols.size(); ++r)
      for (std::size_t k = 0; k < kN; ++k) y[k] += g[r] * cols[r]->w[k];
  }
};

std::vector<double> spd_matrix() {
  std::vector<double> A(kN * kN, 0.0);
  for (std::size_t i = 0; i < kN; ++i)
    for (std::size_t j = 0; j < kN; ++j)
      A[i * kN + j] = (i == j ? 4.0 : 0.0) + 1.0 / (1.0 + static_cast<double>(i + j));
  return A;
}

void add_spring(std::vector<double>& A, const qs::SupportSpring& s, double k) {
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) A[(6 * s.i + a) * kN + 6 * s.i + b] += k * s.n[a] * s.n[b];
}

TEST(SupportUpdate, corrected_base_inverse_solves_the_updated_matrix) {
  const double inv = 1.0 / std::sqrt(3.0);
  const qs::SupportSpring stiffer{0, 0, 2.0, {0, 0, 1}}, opened{1, 0, 1.5, {inv, inv, inv}},
      appeared{2, 1, 3.0, {0, 1, 0}};
  // K0 holds `stiffer` at 2 and `opened` at 1.5; now `stiffer` is at 5, `opened` is gone and
  // `appeared` touches.
  std::vector<double> K0 = spd_matrix();
  add_spring(K0, stiffer, 2.0);
  add_spring(K0, opened, 1.5);
  std::vector<double> P = spd_matrix();
  add_spring(P, stiffer, 5.0);
  add_spring(P, appeared, 3.0);
  flexdem::DenseLU K0lu, Plu;
  ASSERT_TRUE(K0lu.factor(K0, kN));
  ASSERT_TRUE(Plu.factor(P, kN));

  qs::SupportUpdate<DensePolicy> up(DensePolicy{&K0lu, 0});
  up.reset({stiffer, opened}, false);
  qs::SupportSpring now = stiffer;
  now.k = 5.0;
  up.update({now, appeared});
  EXPECT_EQ(up.policy().made, 3) << "one column per contact whose stiffness changed";

  std::vector<double> b(kN);
  for (std::size_t k = 0; k < kN; ++k) b[k] = std::sin(1.0 + static_cast<double>(k));
  std::vector<double> x = b, ref = b;
  K0lu.solve(x);
  up.correct(x);
  Plu.solve(ref);
  for (std::size_t k = 0; k < kN; ++k) EXPECT_NEAR(x[k], ref[k], 1e-13) << k;

  // The same springs again: no new column, the same answer.
  up.update({now, appeared});
  EXPECT_EQ(up.policy().made, 3);
  std::vector<double> y = b;
  K0lu.solve(y);
  up.correct(y);
  for (std::size_t k = 0; k < kN; ++k) EXPECT_EQ(y[k], x[k]) << k;
}

TEST(SupportUpdate, springs_as_in_the_base_matrix_change_nothing) {
  const qs::SupportSpring s{1, 0, 2.0, {0, 0, 1}};
  std::vector<double> K0 = spd_matrix();
  add_spring(K0, s, 2.0);
  flexdem::DenseLU lu;
  ASSERT_TRUE(lu.factor(K0, kN));
  qs::SupportUpdate<DensePolicy> up(DensePolicy{&lu, 0});
  up.reset({s}, true);
  up.update({s});
  EXPECT_EQ(up.policy().made, 0);
  std::vector<double> x(kN, 1.0), y = x;
  up.correct(y);
  EXPECT_EQ(x, y);
}

}  // namespace
