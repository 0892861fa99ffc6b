#pragma once
// What Newton (newton.hpp) needs of a linear solver: the inverse of its tangent, applied to a
// residual to give the constrained step. Two implementations, chosen by test.linear_solver
// (docs/static-solver.md has the measurements behind the default):
//   "cholesky"  FactoredTangent (factored_tangent.hpp): a sparse Cholesky factor (MUMPS) kept
//               across iterations and increments, updated for the supports' contacts, its step
//               corrected by secants: modified Newton; every particle on every rank.
//   "cg-gamg"   IterativeTangent (iterative_tangent.hpp): conjugate gradients on a matrix-free
//   "cg-hypre"  tangent, preconditioned by a kept multigrid hierarchy (GAMG or BoomerAMG) inside
//               a constrained preconditioner: inexact Newton; distributed in slabs.
//   "auto"      cholesky up to `direct_max_particles` particles, cg-gamg above.
//
// Vectors are [6 n] arrays in SI units and storage order over the particles the rank holds
// (layout.hpp). The step solves the KKT system of the constrained problem
//   K dq = f - C lambda,   C^T dq = 0,
// with C the constraints' columns given at begin() (the rigid modes the supports do not hold:
// newton.hpp).
//
// Newton drives an inverse through one iteration as: needs_tangent() -> prepare(evaluation) ->
// solve(residual) -> the line search along the step (and its fallback, when the inverse gave
// one) -> taken() or rejected(). Whether to factor, set up a hierarchy or update a kept one is
// the inverse's own business.
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "quasi_static/layout.hpp"
#include "quasi_static/system.hpp"

namespace flexdem::quasi_static {

/// What prepare() and solve() did, added into by both.
struct TangentStats {
  int iterations = 0;         // Krylov iterations, or substitutions with the factor
  int factorizations = 0;     // new factors or multigrid set-ups
  double seconds_setup = 0;   // factorisation / set-up inside a solve [s]
  double seconds_solve = 0;   // the solve itself [s]
};

/// The inner product of residuals and steps: forces, and moments over a length (newton.cpp),
/// over every particle (collective).
using Dot = std::function<double(const std::vector<double>&, const std::vector<double>&)>;

class TangentInverse {
 public:
  virtual ~TangentInverse() = default;
  virtual const std::string& method() const = 0;

  /// A new system (an increment's equilibrium): the constraints' columns C ([k][6 n] SI; empty:
  /// unconstrained) and the inner product of the line search's norm.
  virtual void begin(const std::vector<std::vector<double>>& C, const Dot& dot) = 0;
  /// Whether the next prepare() needs the evaluation's tangent (Evaluation::pairs).
  virtual bool needs_tangent() const = 0;
  /// Whether the line search's full step should be evaluated with its tangent (it nearly always
  /// becomes the next iterate, whose prepare() needs it).
  virtual bool tangent_at_full_step() const = 0;
  /// Ready for the iterate's evaluation `ev` (its tangent and support springs) plus the ground
  /// stiffness ([6 n], on the diagonal). May take over ev.pairs and ev.selves (left empty).
  virtual void prepare(Evaluation& ev, const std::vector<double>& ground, TangentStats& st) = 0;
  /// The constrained step dq for the residual f, to a relative residual rtol where the method is
  /// iterative. `fallback` is left empty, or given a second step for when dq does worse.
  virtual void solve(const std::vector<double>& f, double rtol, std::vector<double>& dq,
                     std::vector<double>& fallback, TangentStats& st) = 0;
  /// Whether a fresher tangent could give a direction that descends where this one did not.
  virtual bool stale() const = 0;
  /// The line search took q -> q_next, at step length alpha, with the residual's norm from
  /// `before` to `after`; `fell_back`: along the fallback.
  virtual void taken(const std::vector<double>& q, const std::vector<double>& q_next, double alpha,
                     double before, double after, bool fell_back) = 0;
  /// No lower point along the step; `refresh`: the next prepare() makes a fresh tangent.
  virtual void rejected(bool refresh, bool fell_back) = 0;
};

/// The methods test.linear_solver accepts.
const std::vector<std::string>& linear_methods();
/// "auto" resolved for a beam of `particles` particles: cholesky up to direct_max_particles,
/// cg-gamg above; the other names as they are.
std::string resolve_method(const std::string& method, std::size_t particles,
                           std::size_t direct_max_particles);

/// The inverse of `method` (not "auto") for the particles of `layout` at centres x, y, z [m]
/// (the rigid-body modes of the multigrid's near-null space); `rtol` the relative residual of an
/// iterative solve; `length_m` the length that scales the rotations (unknowns.hpp).
std::unique_ptr<TangentInverse> make_tangent_inverse(const std::string& method, const Layout& layout,
                                                     const std::vector<double>& x,
                                                     const std::vector<double>& y,
                                                     const std::vector<double>& z, double rtol,
                                                     double length_m);

}  // namespace flexdem::quasi_static
