#pragma once
// For the files of the static solver that call PETSc: its error codes as exceptions, and the
// event -log_view reports for the matrix-free pair product (pair_operator.cpp).
#include <petscsys.h>

#include <fmt/format.h>

#include "core/errors.hpp"

namespace flexdem::quasi_static {

inline void petsc_check(PetscErrorCode rc, const char* what) {
  if (rc != 0) throw NumericalError(fmt::format("PETSc: {} failed with error code {}", what, rc));
}
#define FLEXDEM_PETSC(call) ::flexdem::quasi_static::petsc_check((call), #call)

/// -log_view's line for CG's and the finest level's matrix-free product (registered by
/// petsc_init).
PetscLogEvent pair_product_event();

}  // namespace flexdem::quasi_static
