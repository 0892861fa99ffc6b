#include "quasi_static/petsc_env.hpp"

#include <cstdlib>

#include <petscmat.h>

#include "quasi_static/petsc_call.hpp"

namespace flexdem::quasi_static {

namespace {

bool g_initialised = false;
PetscLogEvent g_pair_product_event = 0;

void finalize_at_exit() {
  PetscBool fin = PETSC_FALSE;
  PetscFinalized(&fin);
  // OpenMPI keeps (and never frees) what MPI_Init and MPI_Finalize allocate.
  [[maybe_unused]] const LeakCheckOff off;
  if (!fin) PetscFinalize();
}

}  // namespace

PetscLogEvent pair_product_event() { return g_pair_product_event; }

void petsc_init(const std::string& options) {
  if (!g_initialised) {
    // flexdem handles SIGINT / SIGTERM itself (app/interrupt.hpp); PETSc's handlers stay off.
    FLEXDEM_PETSC(PetscOptionsSetValue(nullptr, "-no_signal_handler", nullptr));
    {
      [[maybe_unused]] const LeakCheckOff off;
      FLEXDEM_PETSC(PetscInitializeNoArguments());
    }
    std::atexit(finalize_at_exit);
    FLEXDEM_PETSC(PetscLogEventRegister("FlexPairProduct", MAT_CLASSID, &g_pair_product_event));
    g_initialised = true;
  }
  if (!options.empty()) FLEXDEM_PETSC(PetscOptionsInsertString(nullptr, options.c_str()));
}

int mpi_rank() {
  petsc_init();
  int r = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &r);
  return r;
}

int mpi_size() {
  petsc_init();
  int n = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &n);
  return n;
}

double mpi_sum(double v) {
  if (mpi_size() == 1) return v;
  double out = 0;
  MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  return out;
}

double mpi_max(double v) {
  if (mpi_size() == 1) return v;
  double out = 0;
  MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
  return out;
}

std::vector<double> mpi_allgather(const std::vector<double>& mine) {
  const int size = mpi_size();
  if (size == 1) return mine;
  const int count = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(size)), offsets(static_cast<std::size_t>(size), 0);
  MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, PETSC_COMM_WORLD);
  for (std::size_t r = 1; r < counts.size(); ++r) offsets[r] = offsets[r - 1] + counts[r - 1];
  std::vector<double> all(static_cast<std::size_t>(offsets.back() + counts.back()));
  MPI_Allgatherv(mine.data(), count, MPI_DOUBLE, all.data(), counts.data(), offsets.data(),
                 MPI_DOUBLE, PETSC_COMM_WORLD);
  return all;
}

}  // namespace flexdem::quasi_static
