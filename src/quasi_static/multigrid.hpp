#pragma once
// The multigrid preconditioner of the iterative methods and its policy: "cg-gamg", PETSc's
// smoothed-aggregation multigrid (GAMG) with the six rigid-body modes of every particle as
// near-null space; "cg-hypre", hypre's BoomerAMG. Set up from the AIJ matrix P of a tangent
// (tangent_matrix.hpp); GAMG's finest smoother and residual work on the same tangent without a
// matrix (pair_operator.hpp). On one process GAMG's grid transfers and its middle levels'
// operators run on the thread team (threaded_prolongator.hpp, threaded_operator.hpp).
// The options chosen here are measured choices (docs/static-solver.md, "The multigrid
// preconditioner"); the user's PETSc options (test.petsc_options: -pc_*, -mg_levels_*,
// -pc_gamg_*) override them.
#include <petscpc.h>

#include <string>

namespace flexdem::quasi_static {

class Multigrid {
 public:
  /// `method`: cg-gamg or cg-hypre.
  explicit Multigrid(const std::string& method);
  ~Multigrid();
  Multigrid(const Multigrid&) = delete;
  Multigrid& operator=(const Multigrid&) = delete;

  /// The hierarchy of P, with `op` as the finest level's operator (GAMG; the same tangent as P).
  void set_up(Mat op, Mat P);
  /// z = M^-1 r.
  void apply(Vec r, Vec z) const;
  /// Destroys the preconditioner and makes a new one of the same method (so that nothing of the
  /// old matrix and hierarchy is held: GAMG's smoothers keep references to P).
  void renew();
  const std::string& method() const { return method_; }

 private:
  void make();
  std::string method_;
  PC pc_ = nullptr;
  int threaded_levels_ = 0;     // prolongators of the last set-up applied on the thread team
  int threaded_operators_ = 0;  // middle levels' operators of the last set-up on the team
};

}  // namespace flexdem::quasi_static
