#pragma once
// The multigrid's grid transfers on flexdem's thread team (core/parallel.hpp).
//
// GAMG moves a residual from one level to the next coarser by the restriction P^T and the
// correction back by the interpolation P, with P the level's prolongator, a SeqAIJ matrix on one
// process, which PETSc applies on one thread while everything of flexdem's own runs on the team
// (measured in docs/static-solver.md). Here each prolongator of a set-up hierarchy is wrapped in
// a shell matrix that
// applies the same AIJ over the team:
//   - P x (and w + P x): each row's sum over its entries in column order, as one row of the AIJ;
//   - P^T x (and w + P^T x): the fine rows cut into a fixed number of consecutive blocks, each
//     summed into its own coarse vector (over the coarse columns its rows reach), and those added
//     in block order. The blocks depend on the matrix only, never on the thread count.
// So both give the same bits on any number of threads. They are not PETSc's bits (its AIJ kernels
// pair the terms of rows with the same pattern, "inodes"), so a wrapped hierarchy and an unwrapped
// one agree to rounding only, and a process wraps always or never.
#include <petscksp.h>

#include <cstddef>

namespace flexdem::quasi_static {

/// A shell around the SeqAIJ prolongator `aij` (rows: the finer level) with MatMult, MatMultAdd,
/// MatMultTranspose and MatMultTransposeAdd on the thread team. The shell holds a reference to
/// `aij` and frees it with itself. Throws std::logic_error if `aij` is not a SeqAIJ matrix.
Mat make_threaded_prolongator(Mat aij);

/// Wraps the interpolation (and with it the restriction) of every level of the set-up multigrid
/// `mg` (a PCMG such as GAMG, after PCSetUp) whose prolongator is a SeqAIJ matrix of at least
/// `min_rows` rows; returns how many were wrapped. A new set-up of `mg` makes its own
/// prolongators again, unwrapped. Levels whose prolongator is distributed (MPIAIJ) are left as
/// they are.
int thread_prolongators(PC mg, std::size_t min_rows);

/// Gives every level of `mg` wrapped by thread_prolongators its AIJ prolongator back, as GAMG
/// made it: to be called before `mg` is set up again (GAMG may reuse its prolongators there, in
/// Galerkin products that need the AIJ). Returns how many were restored.
int unthread_prolongators(PC mg);

}  // namespace flexdem::quasi_static
