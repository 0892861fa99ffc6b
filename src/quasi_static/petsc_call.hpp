#pragma once
// For the files of the static solver that call PETSc: its error codes as exceptions, and the
// event -log_view reports for the matrix-free pair product (pair_operator.cpp).
#include <petscsys.h>

#include <fmt/format.h>

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

#include "core/errors.hpp"

namespace flexdem::quasi_static {

inline void petsc_check(PetscErrorCode rc, const char* what) {
  if (rc != 0) throw NumericalError(fmt::format("PETSc: {} failed with error code {}", what, rc));
}
#define FLEXDEM_PETSC(call) ::flexdem::quasi_static::petsc_check((call), #call)

/// Under AddressSanitizer, what is allocated while one of these lives is left out of the leak
/// report: for the allocations of libraries that keep them on purpose (OpenMPI's MPI_Init) or
/// lose them on an error return (PETSc, quasi_static/petsc_options.cpp). Does nothing otherwise.
struct LeakCheckOff {
#if defined(__SANITIZE_ADDRESS__)
  LeakCheckOff() { __lsan_disable(); }
  ~LeakCheckOff() { __lsan_enable(); }
  LeakCheckOff(const LeakCheckOff&) = delete;
  LeakCheckOff& operator=(const LeakCheckOff&) = delete;
#endif
};

/// -log_view's line for CG's and the finest level's matrix-free product (registered by
/// petsc_init).
PetscLogEvent pair_product_event();

}  // namespace flexdem::quasi_static
