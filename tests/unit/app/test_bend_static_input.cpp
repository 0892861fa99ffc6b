// Bad input to the quasi-static bending solver (docs/static-solver.md) fails before any work,
// with a message naming the key, the value and, where there is one, the unit.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "support/cli.hpp"
#include "support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;

class BendStaticInput : public ::testing::Test {
 protected:
  fs::path dir;
  void SetUp() override {
    dir = flexdem::test::temp_dir("flexdem-bend-static-" +
                                  std::string(::testing::UnitTest::GetInstance()
                                                  ->current_test_info()
                                                  ->name()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  // A small lattice beam; `extra` is appended to its [test] table.
  flexdem::testing::CliResult bend(const std::string& test_keys, const std::string& more = "") {
    const fs::path cfg = dir / "case.toml";
    std::ofstream(cfg) << "[specimen]\nsource = \"lattice\"\n[test]\nspan = \"0.8 mm\"\n"
                       << test_keys << "\n" << more;
    return flexdem::testing::run_flexdem("bend " + cfg.string() + " -o " + (dir / "out").string());
  }
};

TEST_F(BendStaticInput, unknown_solver_is_named_with_the_choices) {
  const auto r = bend("solver = \"implicit\"");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'test.solver'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("implicit"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("static"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST_F(BendStaticInput, zero_increments_names_the_key_and_its_bound) {
  const auto r = bend("solver = \"static\"\nincrements = 0");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'test.increments'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(">= 1"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST_F(BendStaticInput, non_positive_tolerance_names_the_key_and_its_bound) {
  const auto r = bend("solver = \"static\"\ntolerance = -1e-8");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'test.tolerance'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("> 0"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

// A static run to fracture (docs/static-fracture.md) damps nothing: the key that asks for
// damping is named, before anything is written.
TEST_F(BendStaticInput, damping_with_static_fracture_is_named_with_its_value_and_unit) {
  const auto r = bend("solver = \"static\"",
                      "[strength]\ndistribution = \"constant\"\nsigma_c = \"5 MPa\"\ntau_c = \"5 MPa\"\n"
                      "[damping]\nviscous_rate = 1e5\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'damping.viscous_rate' = 100000 1/s"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST_F(BendStaticInput, local_damping_with_static_fracture_is_named_with_its_value) {
  const auto r = bend("solver = \"static\"",
                      "[strength]\ndistribution = \"constant\"\nsigma_c = \"5 MPa\"\ntau_c = \"5 MPa\"\n"
                      "[damping]\nlocal = 0.7\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'damping.local' = 0.7"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST_F(BendStaticInput, a_break_tolerance_out_of_range_names_the_key) {
  const auto r = bend("solver = \"static\"\nbreak_tolerance = 0.5",
                      "[strength]\ndistribution = \"constant\"\nsigma_c = \"5 MPa\"\ntau_c = \"5 MPa\"\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'test.break_tolerance'"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

}  // namespace

// A misspelt PETSc option, and a type PETSc does not know, are errors naming the option before
// anything is written (they used to surface as PETSc's error stack after the outputs began).
TEST_F(BendStaticInput, a_misspelt_petsc_option_is_named_before_anything_is_written) {
  const auto r = bend("solver = \"static\"\npetsc_options = \"-ksp_monitor -ksp_rtoll 1e-9\"");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'test.petsc_options'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("-ksp_rtoll is no option"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("-ksp_monitor is"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST_F(BendStaticInput, an_unknown_petsc_type_is_named_before_anything_is_written) {
  const auto r = bend("solver = \"static\"\nlinear_solver = \"cg-gamg\"\npetsc_options = \"-pc_type nosuchpc\"");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'-pc_type nosuchpc'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("Unknown type"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}
