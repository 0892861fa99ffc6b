#pragma once
// The multigrid's coarse-level operators on flexdem's thread team (core/parallel.hpp).
//
// GAMG's coarse levels are SeqAIJ matrices on one process, which PETSc multiplies on one thread:
// each V-cycle applies every level's operator about five times (Chebyshev smoothing down and up,
// the residual), while the other cores wait; on large beams these levels hold tens of millions of
// values (the -log_view measurements are in docs/static-solver.md). Here each such level's operator is
// wrapped in a shell that applies the same AIJ over the team:
//   - A x: each row's sum over its entries in column order; rows with the same columns (the six
//     rows of a block) share their column reads, each keeping its own sum;
//   - the residual b - A x from the same sums.
// A row's sum is one sequence of additions, so the bits do not depend on the thread count. They
// are not PETSc's (its AIJ kernels order some terms otherwise), so a process wraps always or
// never. The level's matrix itself stays the smoother's preconditioning matrix (Jacobi's
// diagonal) and what a later set-up reuses.
#include <petscksp.h>

#include <cstddef>

namespace flexdem::quasi_static {

/// A shell around the square SeqAIJ `aij` with MatMult and MatResidual on the thread team. The
/// shell holds a reference to `aij` and frees it with itself. Throws std::logic_error if `aij` is
/// not a square SeqAIJ matrix.
Mat make_threaded_operator(Mat aij);

/// Wraps the operator of every level of the set-up multigrid `mg` (a PCMG such as GAMG, after
/// PCSetUp) but the finest and the coarsest, whose matrix is a SeqAIJ of at least `min_rows`
/// rows: the smoother's operator and the residual's. Returns how many were wrapped.
int thread_level_operators(PC mg, std::size_t min_rows);

/// Gives every level wrapped by thread_level_operators its AIJ back as its operator: to be
/// called before `mg` is set up again. Returns how many were restored.
int unthread_level_operators(PC mg);

}  // namespace flexdem::quasi_static
