// The generation procedures (generation.procedure, generation.walls) and the relaxed bonding rule
// (bond.target_bonds) of docs/generator.md, "Procedures": each meets the generator's bounds on a
// small specimen and gives a bit-identical specimen on 1 and 2 threads.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "support/temp_dir.hpp"
#include "support/cli.hpp"

namespace fs = std::filesystem;
using flexdem::testing::run_flexdem;
using flexdem::testing::slurp;

namespace {

// 300 particles of the default PSD in a small cube at solid fraction 0.55, as in
// test_generate_command.cpp.
constexpr const char* kSmall = R"(
seed = 11
[specimen]
n = 300
box = ["192 um", "192 um", "192 um"]
solid_volume = 3.9e-12
shell = "6 um"
[generation]
relax_steps = 200
)";

double json_number(const std::string& text, const std::string& key) {
  const std::size_t at = text.find("\"" + key + "\": ");
  if (at == std::string::npos) return std::nan("");
  return std::strtod(text.c_str() + at + key.size() + 4, nullptr);
}

bool json_true(const std::string& text, const std::string& key) {
  return text.find("\"" + key + "\": true") != std::string::npos;
}

/// "generate CONFIG -o OUT --threads T EXTRA" (appended piecewise: GCC 12 reports a false
/// -Wrestrict for chains of std::string operator+ on temporaries).
std::string generate_args(const fs::path& config, const fs::path& out, int threads,
                          const std::string& extra) {
  std::string a = "generate ";
  a += config.string();
  a += " -o ";
  a += out.string();
  a += " --threads ";
  a += std::to_string(threads);
  a += " ";
  a += extra;
  return a;
}

class GenerateProcedure : public ::testing::Test {
 protected:
  fs::path dir =
      flexdem::test::temp_dir("flexdem-generate-procedures");
  void SetUp() override {
    fs::remove_all(dir);
    fs::create_directories(dir);
    std::ofstream(dir / "small.toml") << kSmall;
  }
  void TearDown() override { fs::remove_all(dir); }
  /// Runs the small generation with `set` on 1 and 2 threads; returns the summary of the first
  /// and checks that both specimens are the same bytes.
  std::string generate_on_1_and_2_threads(const std::string& set) {
    std::string summary;
    for (int t : {1, 2}) {
      const fs::path out = dir / (t == 1 ? "t1" : "t2");
      const auto r = run_flexdem(generate_args(dir / "small.toml", out, t, set));
      EXPECT_EQ(r.status, 0) << set << "\n" << r.output;
      if (t == 1) summary = slurp(out / "summary.json");
    }
    const std::string a = slurp(dir / "t1" / "specimen.state");
    EXPECT_FALSE(a.empty());
    EXPECT_EQ(a, slurp(dir / "t2" / "specimen.state"))
        << set << ": the specimen differs between 1 and 2 threads";
    return summary;
  }
};

TEST_F(GenerateProcedure, dynamic_compression_with_the_real_law_meets_the_bounds_on_any_thread_count) {
  const std::string j = generate_on_1_and_2_threads(
      "--set generation.procedure=dynamic --set generation.dynamic_stage_steps=100 "
      "--set generation.dynamic_final_steps=2000");
  EXPECT_TRUE(json_true(j, "bounds_met")) << j;
  EXPECT_NE(j.find("\"procedure\": \"dynamic\""), std::string::npos);
  EXPECT_LE(json_number(j, "max_physical_overlap_rel"), 1e-4);
  EXPECT_LE(json_number(j, "max_residual_force_N"), 5e-5);
  // The real alumina shells carry the compression: at the end of stage A the contact radii of
  // many pairs overlap, and spheres are pushed into the walls (the literal procedure's defect
  // that the soft-core phase repairs).
  EXPECT_GT(json_number(j, "stage_a_contact_pairs"), 300);
  EXPECT_GT(json_number(j, "stage_a_max_wall_penetration_rel"), 0.0);
  EXPECT_GT(json_number(j, "n_bonds"), 300);
}

TEST_F(GenerateProcedure, walls_on_the_contact_radii_meet_the_bounds_on_any_thread_count) {
  const std::string j = generate_on_1_and_2_threads("--set generation.walls=contact");
  EXPECT_TRUE(json_true(j, "bounds_met")) << j;
  EXPECT_NE(j.find("\"walls\": \"contact\""), std::string::npos);
  // The default procedure reports no stage-A figures of the dynamic one.
  EXPECT_EQ(json_number(j, "stage_a_contact_pairs"), 0);
}

TEST_F(GenerateProcedure, target_bonds_bonds_exactly_that_many_closest_pairs_and_says_so) {
  const auto plain = run_flexdem(generate_args(dir / "small.toml", dir / "plain", 1, ""));
  ASSERT_EQ(plain.status, 0) << plain.output;
  const std::string p = slurp(dir / "plain" / "summary.json");
  EXPECT_FALSE(json_true(p, "bond_rule_relaxed"));
  EXPECT_NEAR(json_number(p, "bond_max_gap_m"), 12e-6, 1e-12);
  const auto n = static_cast<long>(json_number(p, "n_bonds"));
  const long target = n + n / 5;
  const auto r = run_flexdem(generate_args(dir / "small.toml", dir / "more", 1,
                                           "--set bond.target_bonds=" + std::to_string(target)));
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string j = slurp(dir / "more" / "summary.json");
  EXPECT_EQ(json_number(j, "n_bonds"), static_cast<double>(target));
  EXPECT_TRUE(json_true(j, "bond_rule_relaxed"));
  // More bonds than the two shells give need a wider gap, and the output says so plainly.
  EXPECT_GT(json_number(j, "bond_max_gap_m"), 12e-6);
  EXPECT_NE(r.output.find("the bonding rule is relaxed"), std::string::npos) << r.output;
  // The packing is the same: only the bonding differs.
  EXPECT_EQ(json_number(j, "packing_density_bulk"), json_number(p, "packing_density_bulk"));
}

}  // namespace
