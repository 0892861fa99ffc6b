#pragma once
// The sparse linear solves of the quasi-static solver, on PETSc (Debian's petsc-dev over
// OpenMPI): the tangent stiffness assembled from the laws' blocks as a matrix of 6 x 6 blocks,
// one block row per particle, and a Krylov or direct solver chosen by name.
//
// Rows are distributed over the MPI ranks in slabs along x: the particles sorted by x, cut into
// contiguous ranges of equal count (Layout). Each rank assembles the block rows of the particles
// it owns; PETSc does the distributed solve. Vectors outside this file are [6 n] arrays in
// storage order over the particles the rank holds (Layout): every particle, or in a distributed
// run its slab with the ghosts (quasi_static/slab.hpp); a solution comes back at all of them.
//
// Methods (test.linear_solver; docs/static-solver.md has the measurements behind the default):
//   "cholesky"  sparse Cholesky of the symmetric matrix, kept as its upper triangle (SBAIJ), by
//               MUMPS, on one or many ranks;
//               newton.cpp keeps the factor across iterations and increments and updates it for
//               the supports' contacts (factor, update_supports, apply below);
//   "cg-gamg"   conjugate gradients with PETSc's smoothed-aggregation multigrid (GAMG), given the
//               six rigid-body modes of every particle as near-null space, set up from an AIJ
//               matrix (block size 6) of the tangent of the set-up; CG's operator, the current
//               tangent, is a matrix-free product over the pair points (no matrix);
//   "cg-hypre"  conjugate gradients with hypre's BoomerAMG (the same AIJ matrix and operator);
//   "auto"      cholesky up to `direct_max_particles` (2,000 particles), cg-gamg above.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "quasi_static/system.hpp"

namespace flexdem::quasi_static {

/// Initialises PETSc (and MPI) on first call; finalised when the process exits. PETSc's own
/// signal handlers stay off, so flexdem's interrupt handling is unchanged. Extra PETSc options
/// ("-ksp_monitor ...") are inserted when given.
void petsc_init(const std::string& options = {});
int mpi_rank();
int mpi_size();
/// Sum over the ranks (deterministic for a fixed rank count).
double mpi_sum(double v);
/// Largest value over the ranks.
double mpi_max(double v);
/// The methods test.linear_solver accepts.
const std::vector<std::string>& linear_methods();

/// Which rank owns which particle: slabs along x. Over the particles a rank holds: every
/// particle (slab_layout), or with a distributed run its slab's owned particles and ghosts
/// (quasi_static/slab.hpp), n of them; the rows count every particle (rank_begin.back()).
struct Layout {
  std::vector<std::uint32_t> global;  // [n] global block row of each particle (storage order)
  std::vector<std::uint32_t> local;   // particles this rank owns, by global row
  std::vector<std::uint8_t> owned;    // [n] 1 where this rank owns the particle
  std::uint32_t row_begin = 0, row_end = 0;  // this rank's global block rows
  std::vector<std::uint32_t> rank_begin;     // [ranks + 1] first global row of each rank
};
/// The layout of every particle (centres x [m]) for this rank of the MPI ranks.
Layout slab_layout(const std::vector<double>& x);
/// The same for rank `rank` of `ranks` (tests; no MPI needed).
Layout slab_layout(const std::vector<double>& x, int rank, int ranks);

struct LinearStats {
  int iterations = 0;       // Krylov iterations (1 for a direct solve)
  double seconds_setup = 0; // assembly and factorisation / preconditioner set-up [s]
  double seconds_solve = 0; // the solve itself [s]
  bool refactored = false;  // cholesky: a new factorisation was made for this solve
};

class LinearSolver {
 public:
  /// `method` as above (not "auto"); `x, y, z` the particle centres [m] (rigid-body modes);
  /// `rtol` the relative residual of an iterative solve; `length_m` the length that turns the
  /// rotations into the unknowns PETSc sees (below), for example the mean radius.
  ///
  /// Units: a rotation's stiffness (k r^2 for a bond, N m/rad) is some 1e-10 of a translation's
  /// (N/m) at r ~ 1e-5 m, so the matrix in SI units is scaled as badly as the radius squared.
  /// PETSc solves for (u, length * theta) instead: the matrix S K S with S = diag(1, 1, 1, 1/l,
  /// 1/l, 1/l), the right-hand side S f and the solution S x. The callers see SI units only.
  LinearSolver(const Layout& layout, const std::string& method, const std::vector<double>& x,
               const std::vector<double>& y, const std::vector<double>& z, double rtol,
               double length_m = 1.0);
  ~LinearSolver();
  LinearSolver(const LinearSolver&) = delete;
  LinearSolver& operator=(const LinearSolver&) = delete;

  /// K = sum of the evaluation's blocks plus diag(ground) ([6 n]). The sparsity
  /// pattern is built on the first call and whenever the pairs change.
  void assemble(const Evaluation& ev, const std::vector<double>& ground);
  /// The same, taking over the evaluation's pair tangents instead of copying them (the iterative
  /// methods keep them as their operator); ev.pairs is left empty, the rest of ev as it was.
  void assemble_taking_pairs(Evaluation& ev, const std::vector<double>& ground);
  /// Iterative methods: lets go of the last assembled tangent's pair tangents and diagonal
  /// blocks (CG's operator) until the next assemble; those of the hierarchy's set-up stay.
  /// Newton calls it after each solve: its next tangent is evaluated while the line search
  /// runs, and with this one still held a third array of pair tangents was alive at that
  /// moment (80 bytes a pair, 0.56 GB at 10^6 spheres). multiply() and solve() need an
  /// assemble after it.
  void release_operator();
  /// y = K x ([6 n] each, SI) with the last assembled tangent: the SBAIJ matrix of
  /// the factor's method, the matrix-free product of the iterative ones.
  void multiply(const std::vector<double>& x, std::vector<double>& y);
  /// Solves K dq = rhs ([6 n]); dq comes back at every particle the rank holds. With
  /// constraints (set_constraints), the step of the constrained problem instead.
  LinearStats solve(const std::vector<double>& rhs, std::vector<double>& dq);
  /// Iterative methods: solve() then returns the step of the constrained problem
  ///   K dq = rhs - C lambda,  C^T dq = 0
  /// (the columns of C [6 n] each, SI), by conjugate gradients on Pi K Pi, with Pi
  /// the orthogonal projection onto the complement of C (in the unknowns PETSc sees) as the
  /// operator's null space; the multigrid preconditioner is that of K. This costs no more than
  /// an unconstrained solve, where the range-space form needs one solve per constraint.
  void set_constraints(const std::vector<std::vector<double>>& C);

  /// Relative residual of the next iterative solves (the Newton solve sets it from how far the
  /// residual is from its tolerance: an inexact Newton method).
  void set_rtol(double rtol);

  const std::string& method() const { return method_; }

  // ---- The factored tangent with low-rank support updates (method "cholesky") ----
  // A Newton iteration needs the inverse of its own tangent K = K_f + (support changes) + (the
  // bonds' small changes since K_f was factored). The supports' contacts change the most
  // (they open, close and stiffen as Hertz contacts) but touch few particles, each a rank-one
  // term k n n^T (SupportSpring); so the inverse used is that of
  //   P = K_f + sum_c u_c d_c u_c^T,   u_c = n_c on the translations of particle i_c,
  // with d_c the contact's stiffness now less its stiffness in K_f, by the Woodbury identity
  //   P^-1 = K_f^-1 - W (I + D U^T W)^-1 D U^T K_f^-1,   W = K_f^-1 U,
  // one column of W per contact, solved once per factor and kept. A solve with P costs one
  // forward and back substitution with the factor and a dense solve of the contacts' count.
  // Newton with P is a modified Newton method: what P leaves out (the bonds' and the particle
  // contacts' change since K_f) sets its linear rate, and newton.cpp factors afresh when that
  // rate is poor.

  /// Assembles the evaluation's tangent (as assemble) and factors it: K_f. Its support springs
  /// become the reference of the updates. The columns of W of the touching contacts and
  /// K_f^-1 kept_rhs (the right-hand sides of apply_kept, by key) are solved here, in one solve
  /// with many right-hand sides.
  void factor(const Evaluation& ev, const std::vector<double>& ground,
              const std::map<int, std::vector<double>>& kept_rhs = {});
  bool has_factor() const;
  /// P for the evaluation's support springs: new contacts get their column of W.
  void update_supports(const Evaluation& ev);
  /// out = P^-1 rhs ([6 n]; the factor's method holds every particle on every rank).
  void apply(const std::vector<double>& rhs, std::vector<double>& out);
  /// out = P^-1 rhs where K_f^-1 rhs was solved once for this factor under `key` (the first
  /// call's rhs): for right-hand sides that change little between calls (the constraint
  /// vectors of newton.cpp, which move with the particles by about 1e-3 of their size).
  void apply_kept(int key, const std::vector<double>& rhs, std::vector<double>& out);
  /// Substitutions with the factor so far (one per solve with P, one per column of W).
  int substitutions() const;

 public:
  struct Impl;  // (public for the PETSc shell callback in the .cpp)

 private:
  void assemble_impl(const Evaluation& ev, const std::vector<double>& ground,
                     std::vector<PairTangent>* take);
  std::unique_ptr<Impl> impl_;
  std::string method_;
};

}  // namespace flexdem::quasi_static
