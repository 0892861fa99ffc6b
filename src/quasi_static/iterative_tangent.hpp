#pragma once
// The iterative tangent inverse (test.linear_solver = "cg-gamg" or "cg-hypre"): conjugate
// gradients on the current tangent as a matrix-free product over the pair points
// (pair_operator.hpp), preconditioned by the constrained multigrid shell (constrained_pc.hpp),
// to a relative residual Newton sets from how far it is from its tolerance (inexact Newton).
//
// The hierarchy is kept across iterations and increments: it only sets how many Krylov
// iterations a solve takes, never its answer. Its policy:
//   - set up afresh when a solve takes more than twice the iterations of the first solve after
//     the last set-up (plus 5), and again within a solve that fails with a kept one;
//   - a kept solve gets three times the iterations of its first solve (and 20), past which a
//     fresh set-up is cheaper;
//   - kept through a new pattern (a contact candidate that appeared, as a rule still open, so
//     that the tangent is the same): P and the hierarchy are made anew for the current pattern
//     at the next set-up only;
//   - the support contacts that touched, opened or stiffened since are taken in by a low-rank
//     update of it (support_update.hpp).
// Rows are distributed over the ranks in slabs (layout.hpp); with a distributed run each rank
// holds only its slab (slab.hpp).
#include <petscksp.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "quasi_static/constrained_pc.hpp"
#include "quasi_static/pair_operator.hpp"
#include "quasi_static/tangent_inverse.hpp"
#include "quasi_static/unknowns.hpp"

namespace flexdem::quasi_static {

/// One solve's figures.
struct LinearStats {
  int iterations = 0;        // Krylov iterations
  double seconds_setup = 0;  // preconditioner set-up [s]
  double seconds_solve = 0;  // the solve itself [s]
  bool refactored = false;   // a new set-up was made for this solve
};

class IterativeTangent final : public TangentInverse {
 public:
  /// `method`: cg-gamg or cg-hypre; x, y, z the centres [m] of the particles `layout` holds (the
  /// rigid-body modes of the near-null space); `rtol` the first solves' relative residual.
  IterativeTangent(const Layout& layout, const std::string& method, const std::vector<double>& x,
                   const std::vector<double>& y, const std::vector<double>& z, double rtol,
                   double length_m);
  ~IterativeTangent() override;

  // ---- TangentInverse ----
  const std::string& method() const override { return method_; }
  void begin(const std::vector<std::vector<double>>& C, const Dot& dot) override;
  bool needs_tangent() const override { return true; }
  bool tangent_at_full_step() const override { return true; }
  void prepare(Evaluation& ev, const std::vector<double>& ground, TangentStats& st) override;
  void solve(const std::vector<double>& f, double rtol, std::vector<double>& dq,
             std::vector<double>& fallback, TangentStats& st) override;
  bool stale() const override { return false; }
  void taken(const std::vector<double>&, const std::vector<double>&, double, double, double,
             bool) override {}
  void rejected(bool, bool) override {}

  // ---- The parts (tests) ----
  /// K = the evaluation's tangent plus diag(ground) ([6 n]), as CG's operator. The pair tangents
  /// are copied (assemble) or taken over (assemble_taking: ev.pairs is left empty).
  void assemble(const Evaluation& ev, const std::vector<double>& ground);
  void assemble_taking(Evaluation& ev, const std::vector<double>& ground);
  /// Lets go of the last assembled tangent's pair tangents and diagonal blocks (CG's operator)
  /// until the next assemble; those of the hierarchy's set-up stay. Newton's next tangent is
  /// evaluated while its line search runs, and with this one still held a third array of pair
  /// tangents was alive at that moment (80 bytes a pair).
  void release_operator() { now_.release(); }
  /// Solves K dq = rhs, or with constraints (begin / set_constraints) the constrained step;
  /// dq comes back at every particle the rank holds.
  LinearStats solve(const std::vector<double>& rhs, std::vector<double>& dq);
  void set_constraints(const std::vector<std::vector<double>>& C);
  void set_rtol(double rtol);
  /// y = K x with the last assembled tangent.
  void multiply(const std::vector<double>& x, std::vector<double>& y);

 private:
  void assemble_impl(const Evaluation& ev, const std::vector<double>& ground,
                     std::vector<PairTangent>* take);
  void create_P(const std::vector<PairTangent>& pairs);
  void renew_P();
  void refill_P();

  std::string method_;
  const Layout& layout_;
  Unknowns unknowns_;
  KSP ksp_ = nullptr;
  MatNullSpace near_null_ = nullptr;  // the six rigid-body modes
  PairOperator now_, setup_;          // the current tangent (CG's) and the set-up's (finest level)
  Mat A_ = nullptr, S0_ = nullptr;    // their shells
  Mat P_ = nullptr;                   // the multigrid set-up's AIJ matrix
  std::unique_ptr<ConstrainedPC> pc_;
  std::vector<std::uint64_t> pattern_;  // the pairs the operator's slots were made for
  bool set_up_ = false;      // the hierarchy has been set up for P's pattern
  bool rebuild_pc_ = true;   // the next solve sets the preconditioner up afresh
  bool P_stale_ = false;     // P has the pattern of the set-up's pairs, not of the current ones
  bool P_fresh_ = false;     // P is new: its values' memory not yet touched
  int its_fresh_ = 0;        // Krylov iterations of the first solve after a set-up
};

}  // namespace flexdem::quasi_static
