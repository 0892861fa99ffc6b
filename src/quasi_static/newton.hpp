#pragma once
// Static equilibrium of the particle system at fixed support positions (docs/static-solver.md):
// Newton–Raphson on the net force and moment of every particle, with a backtracking line search.
//
// Iteration: K dq = f(q), q <- q + alpha dq, with K the tangent of quasi_static/system.hpp plus a
// ground stiffness, f the particles' net loads, and alpha = 1, 1/2, 1/4, ... the first step that
// lowers the residual norm, from a step no longer than lets a support overlap grow by
// max_approach (a Hertz contact at first touch has no stiffness to stop it). The step comes from
// a tangent inverse (tangent_inverse.hpp), which knows whether it factors, sets up a hierarchy
// or keeps one; Newton knows only the residual, the tangent's evaluation and the step.
//
// Rigid-body modes (remove_drift): the step is that of the constrained problem, with the rigid
// modes of drift_modes.hpp held at zero, and the residual is taken without the constraints'
// reactions. The ground stiffness, 1e-8 of the mean pair stiffness per unit mass (and inertia),
// makes K definite along these and any other unheld mode (a beam not yet resting on its
// supports); it enters only the Jacobian, so the equilibrium is unchanged.
//
// Convergence: max over particles of max(|F|, |M| / r_mean) below `tolerance` times the
// reference force (the test's support force), else the solve stops with a message.
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/state.hpp"
#include "quasi_static/drift_modes.hpp"
#include "quasi_static/layout.hpp"
#include "quasi_static/system.hpp"
#include "quasi_static/tangent_inverse.hpp"

namespace flexdem::quasi_static {

struct NewtonOptions {
  double tolerance = 1e-8;     // residual over the reference force
  int max_iterations = 60;
  int max_halvings = 12;       // line search
  bool remove_drift = true;
  double ground = 1e-8;        // ground stiffness relative to the mean pair stiffness
  double linear_rtol = 1e-6;   // the tightest relative residual asked of a linear solve
  // The least relative residual asked of an iterative solve (its forcing term). The tangent
  // leaves out the geometric stiffness, about 1e-3 of the bonds' (system.hpp), so a Newton step
  // does not contract the residual by much more than that however exactly it is solved; a
  // tighter solve costs CG iterations and saves no Newton iteration (docs/static-solver.md).
  // (With it above linear_rtol, linear_rtol no longer binds the iterative methods.)
  double forcing = 1e-3;
  double max_approach_m = 0;   // a step grows no support overlap by more than this (0: no limit)
  // Asked before each iteration (with MPI: stops when it says so on any rank); the solve then
  // throws Stopped. For a run's SIGINT / SIGTERM flag (app/interrupt.hpp).
  std::function<bool()> stop_requested;
};

/// Thrown by equilibrate when NewtonOptions::stop_requested asked it to stop.
struct Stopped : std::runtime_error {
  explicit Stopped(int done)
      : std::runtime_error("the static solve was asked to stop"), iteration(done) {}
  int iteration;  // Newton iterations done in this solve
};

struct NewtonResult {
  int iterations = 0;          // Newton iterations (linear solves)
  int linear_iterations = 0;   // Krylov iterations summed (substitutions with a factor)
  int factorizations = 0;      // new factors or multigrid set-ups
  double residual_N = 0;       // final residual (see above) [N]
  double residual_rel = 0;     // over the reference force
  double seconds_assembly = 0, seconds_linear = 0, seconds_evaluation = 0;
  Evaluation last;             // the evaluation at the converged q (its loads; no pair tangents)
};

/// Finds q with equilibrium, starting from q (the predictor; [6 n] over the particles this rank
/// holds, updated in place). `s` is the committed state `sys` was made from, `layout` says which
/// of its particles this rank owns.
/// `reference_N(ev)` gives the force the residual is measured against from an evaluation (for
/// the bending test: the total force on the supports). Throws NumericalError when the residual
/// does not fall below the tolerance in max_iterations.
NewtonResult equilibrate(const State& s, const System& sys, const Layout& layout,
                         TangentInverse& inverse, const NewtonOptions& opt,
                         const std::function<double(const Evaluation&)>& reference_N,
                         std::vector<double>& q);

}  // namespace flexdem::quasi_static
