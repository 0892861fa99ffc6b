#pragma once
// The PETSc and MPI environment of the static solver (Debian's petsc-dev over OpenMPI): started
// on first use, finalised when the process exits, and the reductions over the ranks that the
// solver's parts share. Nothing here includes PETSc's headers; quasi_static/petsc_call.hpp is
// for the files that call PETSc.
#include <string>
#include <vector>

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
/// Every rank's `mine`, concatenated in rank order, on every rank.
std::vector<double> mpi_allgather(const std::vector<double>& mine);

}  // namespace flexdem::quasi_static
