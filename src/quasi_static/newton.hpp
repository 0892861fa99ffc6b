#pragma once
// Static equilibrium of the particle system at fixed support positions (spec §9): Newton–Raphson
// on the net force and moment of every particle, with a backtracking line search.
//
// Iteration: K dq = f(q), q <- q + alpha dq, with K the tangent of quasi_static/system.hpp plus a
// ground stiffness, f the particles' net loads, and alpha = 1, 1/2, 1/4, ... the first step that
// lowers the residual norm, from a step no longer than lets a support overlap grow by
// max_approach (a Hertz contact at first touch has no stiffness to stop it). With the cholesky
// method K is a kept factor with the current supports' contacts (LinearSolver::factor): modified
// Newton, its step corrected by the secants of the last iterations (secant_memory.hpp, when the
// caller passes a SecantMemory), refactored when a full step lowers the residual by less than a
// factor of 4 or no step along its direction lowers it.
//
// Rigid-body modes (remove_drift): frictionless cylinders hold the beam neither in x and y nor
// against a turn about z. As the explicit run removes the mass-weighted mean x and y velocity and
// the rigid yaw rate after every step (tests_virtual/bending.hpp), the static solve constrains
// the mass-weighted mean x and y displacement and the rigid yaw angle (about the centre of mass,
// the particles' own turns included) to zero, and also the rigid roll about x, which a beam
// resting on one particle per support has no stiffness against (the explicit run lets it roll
// until a second contact forms; the reaction is a pure moment about x and changes no support
// force). Each Newton step is the constrained step (the range-space form of the KKT system,
// newton.cpp), and the residual is taken without the constraints' reactions (their Lagrange
// multipliers: the rigid resultant spread over the particles in proportion to mass and inertia,
// DriftModes). The ground stiffness, 1e-8 of the mean pair stiffness per unit mass (and
// inertia), makes K definite along these and any other unheld mode (a beam not yet resting on
// its supports); it enters only the Jacobian, so the equilibrium is unchanged.
//
// Convergence: max over particles of max(|F|, |M| / r_mean) below `tolerance` times the
// reference force (the test's support force), else the solve stops with a message.
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"
#include "quasi_static/linear_solver.hpp"
#include "quasi_static/secant_memory.hpp"
#include "quasi_static/system.hpp"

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
  // does not contract the residual by much more than that however exactly it is solved: asking
  // the linear solve for 1e-6 took 410 CG iterations on the 3·10^4 bench beam where 1e-3 takes
  // 257, in the same 39 Newton iterations (1e-2: 256 CG iterations but 50 Newton iterations).
  // The equilibrium reached is the same, within the tolerance (docs/static-solver.md).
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
  int linear_iterations = 0;   // Krylov iterations summed (1 per direct solve)
  int factorizations = 0;      // cholesky: new factors made
  double residual_N = 0;       // final residual (see above) [N]
  double residual_rel = 0;     // over the reference force
  double seconds_assembly = 0, seconds_linear = 0, seconds_evaluation = 0;
  Evaluation last;             // the evaluation at the converged q (its loads; no pair tangents)
};

/// Finds q with equilibrium, starting from q (the predictor; [6 n] over the particles this rank
/// holds, updated in place).
/// `reference_N(ev)` gives the force the residual is measured against from an evaluation (for
/// the bending test: the total force on the supports). Throws NumericalError when the residual
/// does not fall below the tolerance in max_iterations.
NewtonResult equilibrate(const Model& m, const State& s, const System& sys, const Layout& layout,
                         LinearSolver& solver, const NewtonOptions& opt,
                         const std::function<double(const Evaluation&)>& reference_N,
                         std::vector<double>& q, SecantMemory* secants = nullptr);

/// The rigid modes the constraints hold (exposed for tests): translation in x and y, the turn
/// about z (yaw) and the turn about x (roll), both through the centre of mass, with the particles'
/// own turns. Constraint k is c_k = M n_k (M: masses and inertias, n_k: the mode), so c_k . q is
/// the mass-weighted rigid displacement of q in mode k.
struct DriftModes {
  static constexpr int kModes = 4;
  /// Modes at the particles' positions, or at the positions moved by q [6 n] when given. The
  /// centre of mass and the Gram matrix are over every particle: each rank adds those it owns
  /// (owned empty: every particle; collective with MPI).
  DriftModes(const Particles& p, const std::vector<std::uint8_t>& owned,
             const std::vector<double>* q = nullptr);
  /// Removes from q its rigid part in the mass metric: q <- q - N G^-1 N^T M q.
  void project_displacement(std::vector<double>& q) const;
  /// Removes from the loads f the constraints' reactions: f <- f - M N G^-1 N^T f.
  void project_load(std::vector<double>& f) const;
  void constraint(int k, std::vector<double>& c) const;
  /// c_k . q over every particle (each rank adds its owned ones; collective with MPI).
  double apply(const std::vector<double>& q, int k) const;

 private:
  void mode(std::size_t a, double (&n)[kModes][6]) const;
  double px(std::size_t a) const { return p_.x[a] + (q_ ? (*q_)[6 * a] : 0.0); }
  double py(std::size_t a) const { return p_.y[a] + (q_ ? (*q_)[6 * a + 1] : 0.0); }
  double pz(std::size_t a) const { return p_.z[a] + (q_ ? (*q_)[6 * a + 2] : 0.0); }
  const Particles& p_;
  const std::vector<double>* q_;
  std::vector<std::uint8_t> owned_;  // a copy: callers pass temporaries
  double X_ = 0, Y_ = 0, Z_ = 0;
  double G_[kModes][kModes];
};

}  // namespace flexdem::quasi_static
