// `flexdem compress` end to end: a small lattice beam in compression and tension writes its
// outputs with the lattice modulus, a stress-strain plot, and a tension run of the same beam
// gives the same E; bad input names the key, the value and the unit, and writes nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

#include "support/cli.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;

namespace flexdem {
namespace {

class CompressCommand : public ::testing::Test {
 protected:
  fs::path dir = test::temp_dir("flexdem_compress");
  void SetUp() override {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  /// A 31 x 4 x 4 bonded lattice with `test` as the [test] table.
  testing::CliResult compress(const std::string& test, const std::string& extra = "") {
    std::ofstream(dir / "c.toml") << "[specimen]\nsource = \"lattice\"\n[lattice]\nn = [31, 4, 4]\n"
                                     "[damping]\nviscous_rate = 3e5\n[run]\nrecord_every = 10\n"
                                     "[output]\nplots = false\n[test]\n"
                                  << test << extra;
    return testing::run_flexdem("compress " + (dir / "c.toml").string() + " -o " +
                                (dir / "out").string() + " --threads 1");
  }
  double result_number(const std::string& key) {
    const std::string text = testing::slurp(dir / "out" / "result.json");
    const auto at = text.find("\"" + key + "\":");
    if (at == std::string::npos) return NAN;
    return std::stod(text.substr(at + key.size() + 3));
  }
};

// test.solver = "static": the same command through the static run, with its solve's figures.
TEST_F(CompressCommand, the_static_test_gives_the_lattice_modulus_and_records_its_solve) {
  const double E_lattice = 1e15 * std::numbers::pi * 11e-6 * 11e-6 / 32e-6;
  const auto r = compress("strain_max = 2e-4\nsolver = \"static\"\nincrements = 5\n");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NEAR(result_number("E_Pa") / E_lattice, 1.0, 0.01) << r.output;
  const std::string text = testing::slurp(dir / "out" / "result.json");
  EXPECT_NE(text.find("\"solver\": \"static\""), std::string::npos) << text;
  EXPECT_EQ(result_number("increments"), 8.0);  // 5 over the window 0.3-1, as long before it
  EXPECT_LE(result_number("residual_rel"), 1e-8);
  EXPECT_NE(r.output.find("static solve:"), std::string::npos) << r.output;
}

TEST_F(CompressCommand, a_lattice_in_compression_and_tension_gives_kn_A_over_l) {
  // Lattice defaults: spacing 32 um, kn 1e15 N/m^3, rb 11 um.
  const double E_lattice = 1e15 * std::numbers::pi * 11e-6 * 11e-6 / 32e-6;
  for (const char* mode : {"compression", "tension"}) {
    const auto r = compress(std::string("mode = \"") + mode + "\"\nstrain_max = 2e-4\n");
    ASSERT_EQ(r.status, 0) << r.output;
    for (const char* f : {"result.json", "stress_strain.csv", "config.resolved.toml"})
      EXPECT_TRUE(fs::exists(dir / "out" / f)) << f;
    EXPECT_NEAR(result_number("E_Pa") / E_lattice, 1.0, 0.01) << mode << "\n" << r.output;
    EXPECT_GT(result_number("fit_r2"), 0.999);
    EXPECT_GT(result_number("stress_end_Pa"), 0.0) << mode;  // positive in the test's direction
    if (std::string(mode) == "compression") {
      // The plot script makes the stress-strain figure of docs/compression.md.
      const std::string cmd = "/usr/bin/python3 " + std::string(FLEXDEM_SOURCE_DIR) +
                              "/scripts/plot_compression.py " + (dir / "out").string() +
                              " > /dev/null";
      ASSERT_EQ(std::system(cmd.c_str()), 0);
      EXPECT_GT(fs::file_size(dir / "out" / "stress_strain.png"), 1000u);
    }
    fs::remove_all(dir / "out");
  }
}

TEST_F(CompressCommand, a_gauge_reaching_into_the_grips_is_rejected_naming_the_lengths) {
  const auto r = compress("gauge = 0.95\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("reach into the grips"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out" / "result.json"));
}

TEST_F(CompressCommand, bad_values_name_the_key_and_a_generated_specimen_points_to_generate) {
  auto r = compress("strain_max = -1e-3\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("test.strain_max"), std::string::npos) << r.output;
  r = compress("", "[strength]\ndistribution = \"constant\"\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("strength.distribution"), std::string::npos) << r.output;
    r = compress("mode = \"shear\"\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("test.mode"), std::string::npos) << r.output;
  std::ofstream(dir / "g.toml") << "[specimen]\nsource = \"generate\"\n";
  r = testing::run_flexdem("compress " + (dir / "g.toml").string() + " -o " +
                           (dir / "out").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("flexdem generate"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

}  // namespace
}  // namespace flexdem
