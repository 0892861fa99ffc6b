#include "quasi_static/dense_columns.hpp"

#include <algorithm>
#include <stdexcept>

#include "core/parallel.hpp"

namespace flexdem::quasi_static {

namespace {
// Rows per task of add_product: a block's y (32 KiB) stays in cache over the panels.
constexpr std::size_t kRowsPerTask = 4096;
}  // namespace

std::size_t DenseColumns::add(const double* values) {
  const std::size_t c = columns_;
  // A new panel is zero in every lane: unused lanes then add 0 * 0.
  if (c % kLanes == 0) panels_.emplace_back(kLanes * rows_, 0.0);
  double* p = panels_.back().data() + c % kLanes;
  for (std::size_t i = 0; i < rows_; ++i) p[kLanes * i] = values[i];
  ++columns_;
  return c;
}

void DenseColumns::add_product(const std::vector<double>& g, double* y) const {
  if (g.size() != columns_)
    throw std::logic_error("DenseColumns::add_product: one factor per column needed");
  std::vector<std::size_t> live;  // the panels with a nonzero factor
  std::vector<double> gp(kLanes * panels_.size(), 0.0);
  for (std::size_t p = 0; p < panels_.size(); ++p) {
    bool any = false;
    for (std::size_t l = 0; l < kLanes && kLanes * p + l < columns_; ++l) {
      gp[kLanes * p + l] = g[kLanes * p + l];
      any = any || g[kLanes * p + l] != 0.0;
    }
    if (any) live.push_back(p);
  }
  if (live.empty()) return;
  const std::size_t n = rows_;
  parallel::for_each_block((n + kRowsPerTask - 1) / kRowsPerTask, [&](std::size_t b) {
    const std::size_t i0 = b * kRowsPerTask, i1 = std::min(n, i0 + kRowsPerTask);
    for (const std::size_t p : live) {
      const double* __restrict w = panels_[p].data();
      const double g0 = gp[kLanes * p], g1 = gp[kLanes * p + 1], g2 = gp[kLanes * p + 2],
                   g3 = gp[kLanes * p + 3];
      double* __restrict yy = y;
      for (std::size_t i = i0; i < i1; ++i) {
        const double* wi = w + kLanes * i;
        yy[i] += ((wi[0] * g0 + wi[1] * g1) + wi[2] * g2) + wi[3] * g3;
      }
    }
  });
}

}  // namespace flexdem::quasi_static
