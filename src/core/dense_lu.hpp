#pragma once
// LU factors of a small dense matrix with partial pivoting (Golub & Van Loan, Matrix
// Computations, 4th ed., Algorithm 3.4.1), row-major: the one dense solve of the project. Its
// users are all small: the rigid-mode Gram matrices of the static solve (4 x 4), the secant
// memory's (depth x depth), the Woodbury capacitance of the support updates (one row per support
// contact), the Voigt bound's 6 x 6 compliance.
//
// The operations are + - * / only, in a fixed order (the pivot is the first largest |a| of the
// column), so a solve has the same bits on every CPU and build (README, "Reproducibility").
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

namespace flexdem {

class DenseLU {
 public:
  DenseLU() = default;
  /// Factors the [size size] row-major matrix `mat`. Returns false (and keeps no factor) when a
  /// pivot is zero: the matrix is singular.
  bool factor(std::vector<double> mat, std::size_t size) {
    m_ = size, a_ = std::move(mat), piv_.resize(m_);
    for (std::size_t c = 0; c < m_; ++c) {
      std::size_t p = c;
      for (std::size_t r = c + 1; r < m_; ++r)
        if (std::fabs(a_[r * m_ + c]) > std::fabs(a_[p * m_ + c])) p = r;
      piv_[c] = p;
      // Only the columns not yet eliminated change places: the multipliers of the earlier
      // columns stay where they were made, so that solve(), which swaps x at the same columns
      // as here, meets each multiplier at the row it was made for. (Swapping them too, as LAPACK
      // does, needs every swap applied to x before the forward substitution.)
      if (p != c)
        for (std::size_t k = c; k < m_; ++k) std::swap(a_[c * m_ + k], a_[p * m_ + k]);
      if (a_[c * m_ + c] == 0.0) {
        m_ = 0;
        return false;
      }
      for (std::size_t r = c + 1; r < m_; ++r) {
        const double f = a_[r * m_ + c] /= a_[c * m_ + c];
        for (std::size_t k = c + 1; k < m_; ++k) a_[r * m_ + k] -= f * a_[c * m_ + k];
      }
    }
    return true;
  }
  /// x <- A^-1 x ([size]).
  void solve(double* x) const {
    for (std::size_t c = 0; c < m_; ++c) {
      std::swap(x[c], x[piv_[c]]);
      for (std::size_t r = c + 1; r < m_; ++r) x[r] -= a_[r * m_ + c] * x[c];
    }
    for (std::size_t r = m_; r-- > 0;) {
      for (std::size_t k = r + 1; k < m_; ++k) x[r] -= a_[r * m_ + k] * x[k];
      x[r] /= a_[r * m_ + r];
    }
  }
  void solve(std::vector<double>& x) const { solve(x.data()); }
  std::size_t size() const { return m_; }

 private:
  std::size_t m_ = 0;
  std::vector<double> a_;          // [m m] L (unit, below the diagonal) and U
  std::vector<std::size_t> piv_;   // [m] the row swapped into place at each column
};

/// x = A^-1 b for a fixed-size matrix (A and b are left as they were); false when A is singular.
template <int N>
bool dense_solve(const double (&A)[N][N], const double (&b)[N], double (&x)[N]) {
  std::vector<double> a(static_cast<std::size_t>(N) * N);
  for (int r = 0; r < N; ++r)
    for (int c = 0; c < N; ++c) a[static_cast<std::size_t>(r) * N + c] = A[r][c];
  DenseLU lu;
  if (!lu.factor(std::move(a), N)) return false;
  for (int r = 0; r < N; ++r) x[r] = b[r];
  lu.solve(x);
  return true;
}

}  // namespace flexdem
