// The check of test.petsc_options (quasi_static/petsc_options.hpp): options the solver reads
// pass, a misspelt one is named, a refused value is named with its option, and options read only
// at a set-up are let through.
#include <gtest/gtest.h>

#include <string>

#include "quasi_static/petsc_options.hpp"

namespace {

namespace qs = flexdem::quasi_static;

TEST(PetscOptions, options_the_solvers_read_pass) {
  EXPECT_EQ(qs::petsc_options_error("", {"auto"}), "");
  EXPECT_EQ(qs::petsc_options_error("-ksp_monitor -ksp_rtol 1e-9", {"cg-gamg"}), "");
  EXPECT_EQ(qs::petsc_options_error("-pc_gamg_threshold 0.05 -mg_levels_ksp_max_it 3", {"cg-gamg"}), "");
  EXPECT_EQ(qs::petsc_options_error("-pc_factor_mat_solver_type petsc", {"cholesky"}), "");
  // "auto" may be either: an option of one of them passes.
  EXPECT_EQ(qs::petsc_options_error("-pc_gamg_threshold 0.05", {"auto"}), "");
}

TEST(PetscOptions, an_option_no_solver_reads_is_named) {
  const std::string e = qs::petsc_options_error("-ksp_rtol 1e-9 -ksp_monitr", {"cg-gamg"});
  EXPECT_NE(e.find("-ksp_monitr is no option"), std::string::npos) << e;
  EXPECT_EQ(e.find("-ksp_rtol"), std::string::npos) << e;
  // A multigrid option for the factor.
  EXPECT_NE(qs::petsc_options_error("-pc_gamg_threshold 0.05", {"cholesky"}).find("-pc_gamg_threshold"),
            std::string::npos);
}

TEST(PetscOptions, a_refused_value_is_named_with_its_option) {
  const std::string e = qs::petsc_options_error("-ksp_monitor -ksp_type nosuchksp", {"cholesky"});
  EXPECT_NE(e.find("'-ksp_type nosuchksp'"), std::string::npos) << e;
  EXPECT_NE(e.find("Unknown type"), std::string::npos) << e;
  EXPECT_NE(qs::petsc_options_error("-ksp_max_it many", {"cg-hypre"}).find("'-ksp_max_it many'"),
            std::string::npos);
}

}  // namespace
