#include "quasi_static/secant_memory.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <stdexcept>

#include "core/dense_lu.hpp"

namespace flexdem::quasi_static {

SecantMemory::SecantMemory(int depth) : depth_(depth) {
  if (depth < 0) throw std::invalid_argument("SecantMemory: the depth must be 0 or more");
}

void SecantMemory::clear() {
  pairs_.clear();
  forget_point();
}

void SecantMemory::drop_pairs() { pairs_.clear(); }

void SecantMemory::forget_point() { have_point_ = have_step_ = false; }

bool SecantMemory::correct(const std::vector<double>& r, std::vector<double>& dq, const Dot& dot) {
  if (depth_ == 0) return false;
  assert(r.size() == dq.size());
  if (have_point_ && have_step_) {
    Pair p;
    p.s = s_last_;
    p.y.resize(r.size());
    p.h.resize(r.size());
    for (std::size_t c = 0; c < r.size(); ++c) {
      p.y[c] = r_last_[c] - r[c];
      p.h[c] = h_last_[c] - dq[c];
    }
    // A step that changed nothing measurable carries no information (and would make Y^T W Y
    // singular).
    if (dot(p.y, p.y) > 0) {
      pairs_.push_back(std::move(p));
      if (static_cast<int>(pairs_.size()) > depth_) pairs_.erase(pairs_.begin());
    }
  }
  r_last_ = r;
  h_last_ = dq;
  have_point_ = true;
  have_step_ = false;
  const int m = static_cast<int>(pairs_.size());
  if (m == 0) return false;
  // gamma = (Y^T W Y)^-1 Y^T W r, with a ridge of 1e-12 of the largest diagonal so that nearly
  // parallel pairs do not blow it up.
  std::vector<double> A(static_cast<std::size_t>(m * m)), g(m);
  double big = 0;
  for (int a = 0; a < m; ++a) {
    g[a] = dot(pairs_[a].y, r);
    for (int b = 0; b <= a; ++b) A[a * m + b] = A[b * m + a] = dot(pairs_[a].y, pairs_[b].y);
    big = std::max(big, A[a * m + a]);
  }
  for (int a = 0; a < m; ++a) A[a * m + a] += 1e-12 * big;
  // (The ridge keeps A definite: its factor has no zero pivot.)
  DenseLU lu;
  if (!lu.factor(std::move(A), static_cast<std::size_t>(m))) return false;
  std::vector<double>& gamma = g;
  lu.solve(gamma);
  for (int a = 0; a < m; ++a) {
    const Pair& p = pairs_[a];
    for (std::size_t c = 0; c < dq.size(); ++c) dq[c] += (p.s[c] - p.h[c]) * gamma[a];
  }
  return true;
}

void SecantMemory::accepted(const std::vector<double>& s) {
  if (!have_point_) return;
  s_last_ = s;
  have_step_ = true;
}

}  // namespace flexdem::quasi_static
