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

}  // namespace flexdem::quasi_static
