#pragma once
// The tangent as an assembled PETSc matrix of 6 x 6 blocks, one block row per particle, in
// PETSc's units (quasi_static/unknowns.hpp): the factor's upper triangle (SBAIJ, for MUMPS) and
// the multigrid set-up's full rows (AIJ, for GAMG and BoomerAMG). Each rank makes the block rows
// of the particles it owns from the evaluation's pair points and the diagonal blocks.
#include <petscmat.h>

#include <vector>

#include "quasi_static/layout.hpp"
#include "quasi_static/pair_operator.hpp"
#include "quasi_static/system.hpp"

namespace flexdem::quasi_static {

/// A new matrix with 6 x 6 blocks of the pattern of `pairs` plus the diagonal blocks, on this
/// rank's rows, preallocated exactly (the type's own counts: full rows for AIJ, their upper
/// triangles for SBAIJ), marked symmetric.
void create_blocked(Mat& M, MatType type, const std::vector<PairTangent>& pairs, const Layout& l);

/// The values of an AIJ matrix made by create_blocked for `pairs`: every block row whole, sorted,
/// in one insertion (AIJ inserts a block at a time about four times slower than a whole sorted
/// row), kRows rows at a time made on the thread team (each row's sums in the same order on any
/// number of threads). Then assembled.
void fill_aij(Mat P, const std::vector<PairTangent>& pairs, const DiagonalBlocks& diag,
              const Layout& l, const double (&scale)[6]);

/// Adds the pairs' blocks on or above the diagonal and the diagonal blocks into an SBAIJ matrix
/// made by create_blocked (the factor's), then assembles it.
void add_upper(Mat A, const std::vector<PairTangent>& pairs, const DiagonalBlocks& diag,
               const Layout& l, const double (&scale)[6]);

}  // namespace flexdem::quasi_static
