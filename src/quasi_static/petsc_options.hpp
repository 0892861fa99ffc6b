#pragma once
// A check of the user's extra PETSc options (test.petsc_options) before a run writes anything:
// each option is given to the Krylov method and preconditioner the linear method makes
// (tangent_inverse.hpp), in a PETSc options database of its own, and
//   - a value PETSc refuses (an unknown -ksp_type or -pc_type, a number that is none) is an
//     error naming the option and PETSc's reason;
//   - an option none of them reads is an error naming it (a misspelling, or an option of
//     another solver), except those read only later, at the multigrid's set-up or the
//     factorisation, or by PETSc itself: -mg_levels_*, -mg_coarse_*, -mat_*, -matptap_*,
//     -matmatmult_*, -matproduct_*, -log_*, -info, -malloc*, -memory_*, -options_*, -on_error_*,
//     -history, -help (these are taken as they are).
#include <string>
#include <vector>

namespace flexdem::quasi_static {

/// "" when `options` suits every method of `methods` (names of linear_methods(), "auto" as
/// cholesky and cg-gamg), else what is wrong with it.
std::string petsc_options_error(const std::string& options, const std::vector<std::string>& methods);

}  // namespace flexdem::quasi_static
