#include "quasi_static/multigrid.hpp"

#include <petscksp.h>

#include <chrono>
#include <cstdlib>

#include <fmt/format.h>

#include "core/stopwatch.hpp"
#include "quasi_static/petsc_call.hpp"
#include "quasi_static/petsc_env.hpp"
#include "quasi_static/threaded_operator.hpp"
#include "quasi_static/threaded_prolongator.hpp"

namespace flexdem::quasi_static {

namespace {
// Prolongators and level operators with fewer rows are left to PETSc: their products take
// microseconds.
constexpr std::size_t kThreadedRows = 4096;


/// Sets a PETSc option unless the user gave it.
void default_option(const char* name, const char* value) {
  PetscBool has = PETSC_FALSE;
  FLEXDEM_PETSC(PetscOptionsHasName(nullptr, nullptr, name, &has));
  if (!has) FLEXDEM_PETSC(PetscOptionsSetValue(nullptr, name, value));
}
}  // namespace

Multigrid::Multigrid(const std::string& method) : method_(method) { make(); }

Multigrid::~Multigrid() {
  if (pc_) PCDestroy(&pc_);
}

void Multigrid::make() {
  FLEXDEM_PETSC(PCCreate(PETSC_COMM_WORLD, &pc_));
  threaded_levels_ = threaded_operators_ = 0;
  if (method_ == "cg-gamg") {
    FLEXDEM_PETSC(PCSetType(pc_, PCGAMG));
    // Weak graph edges below 0.02 dropped, and two smoothing steps per level: with the finest
    // level matrix-free a second step costs less than the iterations it saves.
    PetscReal threshold = 0.02;
    FLEXDEM_PETSC(PCGAMGSetThreshold(pc_, &threshold, 1));
    default_option("-mg_levels_ksp_max_it", "2");
    // The Galerkin products' intermediate data (on several ranks: the transposed prolongator
    // and the gathered rows of the other ranks) freed once the coarse matrix is made, instead
    // of kept for a numeric-only redo that this solver never asks for (a set-up is always a
    // full one). (A user's -pc_gamg_reuse_interpolation true needs them: then also
    // -mat_product_clear false.)
    default_option("-mat_product_clear", "true");
    // A set-up on the same pattern reuses the last one's prolongators (PETSc 3.18's default,
    // set here because unthread_prolongators is there for it), but the Chebyshev smoothers
    // estimate their eigenvalues from the new operators, with CG: GAMG's own estimates come from
    // its prolongator smoothing, which a reuse skips, and with the old ones the smoothers of a
    // thousand times stiffer tangent diverged (test a_set_up_again_on_the_same_pattern_gives_
    // the_step_of_a_fresh_solver).
    FLEXDEM_PETSC(PCGAMGSetReuseInterpolation(pc_, PETSC_TRUE));
    FLEXDEM_PETSC(PCGAMGSetUseSAEstEig(pc_, PETSC_FALSE));
    default_option("-mg_levels_esteig_ksp_type", "cg");
  } else {
    FLEXDEM_PETSC(PCSetType(pc_, PCHYPRE));
    FLEXDEM_PETSC(PCHYPRESetType(pc_, "boomeramg"));
  }
  // The user's PETSc options (-pc_*) override the choices here.
  FLEXDEM_PETSC(PCSetFromOptions(pc_));
  // GAMG's finest smoother and residual on the operator, its set-up on P.
  if (method_ == "cg-gamg") FLEXDEM_PETSC(PCSetUseAmat(pc_, PETSC_TRUE));
}

void Multigrid::renew() {
  // (PCReset of GAMG left two references to P: its smoothers' Krylov methods keep theirs.)
  FLEXDEM_PETSC(PCDestroy(&pc_));
  make();
}

void Multigrid::apply(Vec r, Vec z) const { FLEXDEM_PETSC(PCApply(pc_, r, z)); }

void Multigrid::set_up(Mat op, Mat P) {
  // (GAMG's own AIJ prolongators back first: a set-up may reuse them in its Galerkin products.)
  if (threaded_levels_ > 0) unthread_prolongators(pc_), threaded_levels_ = 0;
  if (threaded_operators_ > 0) unthread_level_operators(pc_), threaded_operators_ = 0;
  FLEXDEM_PETSC(PCSetOperators(pc_, op, P));
  const auto t0 = std::chrono::steady_clock::now();
  FLEXDEM_PETSC(PCSetUp(pc_));
  const double s_multigrid = seconds_since(t0);
  // GAMG's grid transfers and middle levels on the thread team: on one process always,
  // whatever the thread count, so that the bits do not depend on it.
  if (method_ == "cg-gamg" && mpi_size() == 1) {
    threaded_levels_ = thread_prolongators(pc_, kThreadedRows);
    threaded_operators_ = thread_level_operators(pc_, kThreadedRows);
  }
  if (!std::getenv("FLEXDEM_NEWTON_DEBUG")) return;
  std::string line;
  if (method_ == "cg-gamg") {
    // The hierarchy, finest level first: what each level's products cost.
    PetscInt nlev = 0;
    FLEXDEM_PETSC(PCMGGetLevels(pc_, &nlev));
    for (PetscInt lev = nlev - 1; lev >= 0; --lev) {
      KSP smoother;
      FLEXDEM_PETSC(PCMGGetSmoother(pc_, lev, &smoother));
      Mat Al, Pl;
      FLEXDEM_PETSC(KSPGetOperators(smoother, &Al, &Pl));
      PetscInt rows = 0, cols = 0;
      FLEXDEM_PETSC(MatGetSize(Pl, &rows, &cols));
      MatInfo info;
      FLEXDEM_PETSC(MatGetInfo(Pl, MAT_GLOBAL_SUM, &info));
      line += fmt::format(" {}: {} rows, {:.3g} nonzeros ({:.0f} a row);", nlev - 1 - lev, rows,
                          info.nz_used, rows ? info.nz_used / static_cast<double>(rows) : 0.0);
    }
    fmt::print(stderr, "linear solver: hierarchy of {} levels:{}\n", nlev, line);
  }
  fmt::print(stderr, "linear solver: multigrid set-up {:.3f} s, its levels on the thread team {:.3f} s\n",
             s_multigrid, seconds_since(t0) - s_multigrid);
}

}  // namespace flexdem::quasi_static
