#pragma once
// The support update of a kept tangent inverse, by the Woodbury identity: one template for the
// factor's (factored_tangent.cpp) and the kept multigrid hierarchy's (iterative_tangent.cpp).
//
// A Newton iteration needs the inverse of its own tangent K = K_0 + (support changes) + (the
// bonds' small changes since K_0). The supports' contacts change the most (they open, close and
// stiffen as Hertz contacts) but touch few particles, each a rank-one term k n n^T
// (SupportSpring); so the inverse used is that of
//   P = K_0 + sum_c u_c d_c u_c^T,   u_c = n_c on the translations of particle i_c,
// with d_c the contact's stiffness now less its stiffness in K_0, by the Woodbury identity
//   P^-1 = M - W (I + D U^T W)^-1 D U^T M,   M = K_0^-1 (or its multigrid), W = M U,
// one column of W per contact, made once per K_0 and kept. Applying P^-1 costs one application
// of M and a dense solve of the contacts' count.
//
// The template is given how it applies M and where W lives (the policy):
//   using Handle;                                   // where a column of W is kept
//   void clear();                                   // every column of W freed
//   void make(Column& c);                           // c.w = M u_c
//   void dots(cols, const Y& y, out);               // out[r] = u_r . y   (y: a vector it solves)
//   void column_dots(cols, const Column& c, out);   // out[r] = u_r . w_c
//   void add(cols, const std::vector<double>& g, Y& y);  // y += sum_r g[r] w_r, in r order
// with `cols` the active columns in order (std::vector<const Column*>).
#include <cstdint>
#include <cstdlib>
#include <chrono>
#include <unordered_map>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "core/dense_lu.hpp"
#include "core/errors.hpp"
#include "quasi_static/layout.hpp"
#include "quasi_static/system.hpp"

namespace flexdem::quasi_static {

/// Every rank's support springs (each rank evaluates those of the particles it owns) with their
/// particle as its global block row (SupportSpring::i), in the same order on every rank: on one
/// process the evaluation's own (particle, support) order, with MPI that of (row, support). (The
/// order sets that of the support update's columns, hence the bits.) A row names a particle on
/// every rank, where a storage index names one only on a rank that holds it (a distributed
/// run's slab, quasi_static/slab.hpp). Collective.
std::vector<SupportSpring> all_springs(const std::vector<SupportSpring>& mine, const Layout& layout);

/// One column of a support update: a contact and, once made, its column of W.
template <class Handle>
struct SupportColumn {
  std::uint32_t i;   // particle (global block row)
  double n[3];       // u_c: the contact's normal when first seen
  double k_ref;      // its stiffness in K_0 (0: not touching then)
  Handle w{};        // M u_c, once made
  bool made = false;
};

template <class Policy>
class SupportUpdate {
 public:
  using Handle = typename Policy::Handle;
  using Column = SupportColumn<Handle>;

  explicit SupportUpdate(Policy policy) : policy_(std::move(policy)) {}
  Policy& policy() { return policy_; }
  std::vector<Column>& columns() { return cols_; }

  /// A new K_0: the springs (all_springs) are in it. With `open_too`, springs without stiffness
  /// get their column now too (the factor's order of columns), else when they first touch.
  void reset(const std::vector<SupportSpring>& springs, bool open_too) {
    cols_.clear(), col_of_.clear(), active_.clear(), d_.clear();
    policy_.clear();
    for (const SupportSpring& sp : springs) {
      if (!open_too && sp.k <= 0) continue;
      col_of_[key(sp)] = cols_.size();
      cols_.push_back(Column{sp.i, {sp.n[0], sp.n[1], sp.n[2]}, sp.k});
    }
  }

  /// P for the springs now (all_springs): d_c of every column, the new columns of W, and the
  /// capacitance I + D U^T W factored. Returns the columns made.
  std::size_t update(const std::vector<SupportSpring>& springs) {
    const std::vector<double> dc = changes(springs);
    active_.clear(), d_.clear();
    std::size_t made = 0;
    for (std::size_t c = 0; c < cols_.size(); ++c) {
      if (dc[c] == 0.0) continue;
      Column& col = cols_[c];
      if (!col.made) {
        policy_.make(col);
        col.made = true;
        ++made;
      }
      active_.push_back(&col);
      d_.push_back(dc[c]);
    }
    const std::size_t m = active_.size();
    if (m == 0) return made;
    std::vector<double> C(m * m, 0.0), dots;
    for (std::size_t c = 0; c < m; ++c) {
      policy_.column_dots(active_, *active_[c], dots);
      for (std::size_t r = 0; r < m; ++r) C[r * m + c] = (r == c ? 1.0 : 0.0) + d_[r] * dots[r];
    }
    if (!cap_.factor(std::move(C), m))
      throw NumericalError("the support update of the tangent's inverse is singular");
    return made;
  }

  /// y <- y - W (I + D U^T W)^-1 D U^T y: from M y to P^-1 of what M was applied to.
  template <class Y>
  void correct(Y& y) {
    const std::size_t m = active_.size();
    if (m == 0) return;
    std::vector<double> g;
    policy_.dots(active_, y, g);
    for (std::size_t r = 0; r < m; ++r) g[r] *= -d_[r];
    cap_.solve(g);
    policy_.add(active_, g, y);
  }

 private:
  static std::uint64_t key(const SupportSpring& sp) { return (std::uint64_t{sp.i} << 32) | sp.body; }
  /// d_c for every column: the stiffness of the springs seen along the column's normal u_c now,
  /// less the column's stiffness in K_0 (k_ref). A spring without a column gets one (k_ref 0).
  /// The spring and u_c differ by the particle's turn round the support since the contact was
  /// first seen: about 1e-4 rad.
  std::vector<double> changes(const std::vector<SupportSpring>& springs) {
    std::vector<double> dc(cols_.size());
    for (std::size_t c = 0; c < cols_.size(); ++c) dc[c] = -cols_[c].k_ref;
    for (const SupportSpring& sp : springs) {
      auto it = col_of_.find(key(sp));
      if (it == col_of_.end()) {
        // (The active pointers of the last update are not used again before the next one.)
        it = col_of_.emplace(key(sp), cols_.size()).first;
        cols_.push_back(Column{sp.i, {sp.n[0], sp.n[1], sp.n[2]}, 0.0});
        dc.push_back(0.0);
      }
      const Column& c = cols_[it->second];
      // The same normal as the column's gives cs = 1 exactly: its dot product with itself can
      // round to 1 - 1e-16, and the d_c of 1e-16 k that made asked for M u_c (a V-cycle of the
      // hierarchy) for every contact at the first solve after a set-up.
      const bool same = c.n[0] == sp.n[0] && c.n[1] == sp.n[1] && c.n[2] == sp.n[2];
      const double cs = same ? 1.0 : c.n[0] * sp.n[0] + c.n[1] * sp.n[1] + c.n[2] * sp.n[2];
      dc[it->second] += sp.k * cs * cs;
    }
    return dc;
  }

  Policy policy_;
  std::vector<Column> cols_;
  std::unordered_map<std::uint64_t, std::size_t> col_of_;  // (particle row, body) -> column
  std::vector<const Column*> active_;                       // columns with d_c != 0
  std::vector<double> d_;                                   // [active] d_c [N/m]
  DenseLU cap_;                                             // I + D U^T W over the active columns
};

}  // namespace flexdem::quasi_static
