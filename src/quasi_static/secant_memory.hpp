#pragma once
// Multisecant correction of a kept factor's Newton step (the cholesky path of newton.cpp).
//
// Modified Newton on a kept factor P converges linearly, at the rate at which P misses the
// current tangent K. The supports' contacts are in P exactly (support_update.hpp);
// what P misses is the change since it was factored of the bonds and of the Hertz contacts
// between bonded particles under the supports, a change of low rank. Every iteration measures
// it along its own step: the step s_j = q_{j+1} - q_j changed the residual by
// y_j = r_j - r_{j+1} ≈ K s_j, and the factor's inverse H0 took y_j to h_j = H0 y_j. The
// multisecant inverse of the "bad" Broyden type (Eyert 1996; Fang and Saad 2009, their type-II
// Anderson mixing)
//   H = H0 + (S - H0 Y) (Y^T W Y)^-1 Y^T W,     S = [s_j], Y = [y_j], H0 Y = [h_j],
// maps every kept y_j to its s_j and acts as H0 on residuals the y_j do not span. Its step
// H r = H0 r + sum_j (s_j - h_j) gamma_j, gamma = (Y^T W Y)^-1 Y^T W r, costs no solve beyond
// H0 r: h_j is the difference of two steps already made. W weighs forces and moments (over a
// length) as the residual norm does.
//
// On the reference specimen (docs/static-solver.md) the correction kept the factor of the
// settled beam for the whole test: two factors instead of four.
//
// The pairs are kept from one increment to the next (the tangent changes little between them)
// and belong to one factor: clear() when a new one is made. H0 changes slightly between
// iterations too (the supports' update), which the pairs do not follow; the caller tries the
// plain step H0 r when the corrected one fails (newton.cpp).
#include <cstddef>
#include <functional>
#include <vector>

namespace flexdem::quasi_static {

class SecantMemory {
 public:
  /// Inner product of two load vectors [6 n] (the same on every rank).
  using Dot = std::function<double(const std::vector<double>&, const std::vector<double>&)>;

  /// Keeps at most `depth` pairs (the oldest is dropped first); depth 0 never corrects.
  explicit SecantMemory(int depth = kDefaultDepth);
  static constexpr int kDefaultDepth = 4;

  int depth() const { return depth_; }
  std::size_t pairs() const { return pairs_.size(); }

  /// Forgets everything: a new factor (the pairs' h_j belong to the old one).
  void clear();
  /// Forgets the pairs but not the last point: a corrected step that did worse than the plain one.
  void drop_pairs();
  /// Forgets the last point: a new system (increment), whose residuals are measured from
  /// another committed state, or a step that was not taken.
  void forget_point();

  /// At a point with residual r [6 n] where the factor gave the step dq = H0 r: completes the
  /// pair of the step accepted from the last point (accepted()), then makes dq the corrected
  /// step H r. Returns true when dq was changed (there was at least one pair).
  bool correct(const std::vector<double>& r, std::vector<double>& dq, const Dot& dot);
  /// The step taken from the last point of correct(): s = q_new - q_old [6 n].
  void accepted(const std::vector<double>& s);

 private:
  struct Pair {
    std::vector<double> s, y, h;  // [6 n] each: the step, the residual change, H0 of it
  };
  int depth_;
  std::vector<Pair> pairs_;
  bool have_point_ = false, have_step_ = false;
  std::vector<double> r_last_, h_last_, s_last_;  // the last point: r, H0 r, and its step
};

}  // namespace flexdem::quasi_static
