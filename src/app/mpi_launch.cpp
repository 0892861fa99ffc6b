#include "app/mpi_launch.hpp"

#include <cstdlib>
#include <initializer_list>
#include <string>

#include <fmt/format.h>

#include "core/errors.hpp"

namespace flexdem::app {

namespace {
// The first of the variables that is set and a positive integer; `fallback` otherwise.
int env_int(std::initializer_list<const char*> names, int fallback) {
  for (const char* n : names) {
    const char* v = std::getenv(n);
    if (!v || !*v) continue;
    char* end = nullptr;
    const long k = std::strtol(v, &end, 10);
    if (end && *end == '\0' && k >= 0 && k < 1000000) return static_cast<int>(k);
  }
  return fallback;
}
}  // namespace

// Open MPI's mpirun sets OMPI_COMM_WORLD_SIZE / _RANK; MPICH's Hydra and Slurm's PMI set
// PMI_SIZE / PMI_RANK.
int launched_ranks() { return env_int({"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"}, 1); }
int launched_rank() { return env_int({"OMPI_COMM_WORLD_RANK", "PMI_RANK"}, 0); }

void refuse_mpi_launch(const std::string& what) {
  const int n = launched_ranks();
  if (n <= 1) return;
  if (launched_rank() != 0) std::exit(2);
  throw InputError(fmt::format(
      "{} runs on one process, and this one was started as one of {} MPI ranks (mpirun -n {}): "
      "each rank would run the whole command into the same output directory. Only `flexdem "
      "bend` with test.solver = \"static\" and `flexdem bench static` run on several processes "
      "(docs/static-solver.md); run this command without mpirun",
      what, n, n));
}

}  // namespace flexdem::app
