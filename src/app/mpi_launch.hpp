#pragma once
// Whether this process was started by mpirun (or mpiexec) as one of several ranks, read from the
// launcher's environment before MPI is started: only the quasi-static bending solve is
// distributed (quasi_static/slab.hpp). Every other command, run by each of N ranks, would run
// N copies of itself into the same output directory, so it refuses (docs/static-solver.md,
// "More than one process").
#include <string>

namespace flexdem::app {

/// The ranks of the launch (OMPI_COMM_WORLD_SIZE or PMI_SIZE; 1 without either).
int launched_ranks();
/// This process's rank in it (0 without a launch).
int launched_rank();

/// Throws InputError naming `what` when the launch has more than one rank; ranks other than 0
/// exit quietly with status 2 instead, so that the message is printed once.
void refuse_mpi_launch(const std::string& what);

}  // namespace flexdem::app
