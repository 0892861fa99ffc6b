#pragma once
// Dense columns over this rank's unknowns, stored in panels of kLanes columns interleaved by row
// (panel p, row i, lane l: values[p][kLanes i + l]), for the support update's W = M^-1 U of a
// kept multigrid hierarchy (constrained_pc.cpp, the support update): y += W g then reads W once,
// kLanes values at a time, and y once, on the thread team. (As separate PETSc vectors applied
// with VecMAXPY, k columns read y k / 4 times on one thread, at every CG iteration: the
// measurements are in docs/static-solver.md.)
#include <cstddef>
#include <vector>

#include "core/aligned.hpp"

namespace flexdem::quasi_static {

class DenseColumns {
 public:
  static constexpr std::size_t kLanes = 4;

  /// Columns of `rows` values each (rows: this rank's unknowns); none yet.
  explicit DenseColumns(std::size_t rows = 0) : rows_(rows) {}

  std::size_t rows() const { return rows_; }
  std::size_t columns() const { return columns_; }
  /// Appends a column; returns its index.
  std::size_t add(const double* values);
  double at(std::size_t column, std::size_t row) const {
    return panels_[column / kLanes][kLanes * row + column % kLanes];
  }
  /// y[i] += sum_c W[i][c] g[c] over the columns c with g[c] != 0 (g: [columns()]). Each row's
  /// sum runs over the panels in order, each panel's lanes in order, so the bits do not depend
  /// on the thread count; a panel whose g are all zero is skipped.
  void add_product(const std::vector<double>& g, double* y) const;
  /// Frees every column.
  void clear() {
    panels_.clear();
    columns_ = 0;
  }

 private:
  std::size_t rows_ = 0, columns_ = 0;
  std::vector<avec<double>> panels_;  // [panels] of [rows * kLanes]
};

}  // namespace flexdem::quasi_static
