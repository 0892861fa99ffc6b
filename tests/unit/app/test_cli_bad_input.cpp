// Bad input at the command line: each case fails before any work with a message naming the key,
// the value and the unit, and leaves no output directory behind.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "support/temp_dir.hpp"
#include "support/cli.hpp"

namespace {

namespace fs = std::filesystem;

using Result = flexdem::testing::CliResult;

Result run(const std::string& args) { return flexdem::testing::run_flexdem(args); }

class CliBadInput : public ::testing::Test {
 protected:
  fs::path dir;
  void SetUp() override {
    dir = flexdem::test::temp_dir("flexdem-cli-" + std::string(::testing::UnitTest::GetInstance()
                                                          ->current_test_info()
                                                          ->name()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  Result run_config(const std::string& toml, const std::string& extra = "") {
    const fs::path cfgp = dir / "case.toml";
    std::ofstream(cfgp) << toml;
    return run("run " + cfgp.string() + " -o " + (dir / "out").string() + " " + extra);
  }
  bool output_exists() const { return fs::exists(dir / "out"); }
};

constexpr const char* kSmall = R"(
[lattice]
n = [3, 3, 3]
[run]
steps = 2
)";

TEST_F(CliBadInput, small_valid_config_runs_and_writes_every_output) {
  const Result r = run_config(kSmall);
  ASSERT_EQ(r.status, 0) << r.output;
  for (const char* f : {"config.resolved.toml", "series.csv", "particles.pvd", "bonds.pvd",
                        "final.state", "summary.json"})
    EXPECT_TRUE(fs::exists(dir / "out" / f)) << f;
  std::ifstream in(dir / "out" / "config.resolved.toml");
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(text.find("flexdem 0."), std::string::npos);
  EXPECT_NE(text.find("commit"), std::string::npos);
}

TEST_F(CliBadInput, unknown_key_is_named_with_a_suggestion) {
  const Result r = run_config("[bond]\nkn_kt_ration = 1.16\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("unknown key 'bond.kn_kt_ration'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("did you mean 'bond.kn_kt_ratio'"), std::string::npos) << r.output;
  EXPECT_FALSE(output_exists());
}

TEST_F(CliBadInput, negative_radius_names_key_value_and_unit) {
  const Result r = run_config("[lattice]\nradius = \"-15 um\"\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'lattice.radius'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("-15 um"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("must be > 0 m"), std::string::npos) << r.output;
  EXPECT_FALSE(output_exists());
}

TEST_F(CliBadInput, restitution_above_one_is_out_of_range) {
  const Result r = run_config("[contact]\nrestitution = 1.2\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'contact.restitution' = 1.2"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("must be <= 1"), std::string::npos) << r.output;
  EXPECT_FALSE(output_exists());
}

TEST_F(CliBadInput, missing_required_key_is_named_with_its_unit) {
  // A body needs a position (metres).
  const Result r = run_config("[[body]]\nname = \"upper\"\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("required key 'body[0].position'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(" m"), std::string::npos) << r.output;
  EXPECT_FALSE(output_exists());
}

TEST_F(CliBadInput, bad_override_names_the_set_option) {
  const Result r = run_config(kSmall, "--set bond.kn=-5e14");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("--set bond.kn=-5e14"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("N/m^3"), std::string::npos) << r.output;
  EXPECT_FALSE(output_exists());
}

TEST_F(CliBadInput, wrong_unit_for_a_length_is_rejected) {
  const Result r = run_config("[lattice]\nspacing = \"32 us\"\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'lattice.spacing'"), std::string::npos) << r.output;
  EXPECT_FALSE(output_exists());
}

TEST_F(CliBadInput, existing_output_directory_is_not_overwritten_without_force) {
  fs::create_directories(dir / "out");
  std::ofstream(dir / "out" / "keep.txt") << "precious\n";
  const Result r = run_config(kSmall);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("--force"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out" / "series.csv"));
  const Result forced = run_config(kSmall, "--force");
  EXPECT_EQ(forced.status, 0) << forced.output;
  EXPECT_TRUE(fs::exists(dir / "out" / "keep.txt"));
}

TEST(CliDocs, config_reference_in_docs_matches_the_schema) {
  const Result r = run("config-reference");
  ASSERT_EQ(r.status, 0);
  std::ifstream in(std::string(FLEXDEM_SOURCE_DIR) + "/docs/config.md");
  const std::string doc((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(doc, r.output) << "docs/config.md is stale: regenerate it with "
                              "`flexdem config-reference > docs/config.md`";
}

TEST(CliDocs, bend_config_reference_in_docs_matches_the_schema) {
  const Result r = run("config-reference --bend");
  ASSERT_EQ(r.status, 0);
  std::ifstream in(std::string(FLEXDEM_SOURCE_DIR) + "/docs/bend-config.md");
  const std::string doc((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(doc, r.output) << "docs/bend-config.md is stale: regenerate it with "
                              "`flexdem config-reference --bend > docs/bend-config.md`";
}

TEST(CliDocs, compress_config_reference_in_docs_matches_the_schema) {
  const Result r = run("config-reference --compress");
  ASSERT_EQ(r.status, 0);
  std::ifstream in(std::string(FLEXDEM_SOURCE_DIR) + "/docs/compress-config.md");
  const std::string doc((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(doc, r.output) << "docs/compress-config.md is stale: regenerate it with "
                              "`flexdem config-reference --compress > docs/compress-config.md`";
}

TEST(CliDocs, generator_config_reference_in_docs_matches_the_schema) {
  const Result r = run("config-reference --generate");
  ASSERT_EQ(r.status, 0);
  std::ifstream in(std::string(FLEXDEM_SOURCE_DIR) + "/docs/generator-config.md");
  const std::string doc((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(doc, r.output) << "docs/generator-config.md is stale: regenerate it with "
                              "`flexdem config-reference --generate > docs/generator-config.md`";
}

}  // namespace

namespace {

// `flexdem bend` input checks (spec §5 geometry), all before any work. A 41-sphere lattice beam
// (1.28 mm long) keeps them quick.
class BendBadInput : public CliBadInput {
 protected:
  Result bend(const std::string& test_table) {
    const fs::path cfgp = dir / "bend.toml";
    std::ofstream(cfgp) << "[specimen]\nsource = \"lattice\"\n[lattice]\nn = [41, 4, 4]\n"
                        << "[test]\n" << test_table;
    return run("bend " + cfgp.string() + " -o " + (dir / "out").string());
  }
};

TEST_F(BendBadInput, small_lattice_bend_writes_every_output) {
  const Result r = bend("span = \"1.152 mm\"\ndz_max = \"0.05 um\"\n");
  ASSERT_EQ(r.status, 0) << r.output;
  for (const char* f : {"result.json", "force_displacement.csv", "force_network.csv",
                        "particles.pvd", "bonds.pvd", "config.resolved.toml"})
    EXPECT_TRUE(fs::exists(dir / "out" / f)) << f;
  std::ifstream in(dir / "out" / "result.json");
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  for (const char* k : {"\"E_Pa\"", "\"E_std_err_Pa\"", "\"E_voigt_Pa\"", "\"fit_window_m\"",
                        "\"fit_r2\"", "\"slope_N_per_m\"", "\"kinetic_to_elastic_max\"",
                        "\"a_m\"", "\"span_m\"", "\"v_load_m_per_s\"", "\"kn_N_per_m3\"",
                        "\"kt_N_per_m3\"", "\"rb_m\"", "\"dt_s\"", "\"steps\"", "\"wall_time_s\""})
    EXPECT_NE(text.find(k), std::string::npos) << k;
  // The plot script turns the outputs into the four figures of docs/bending.md.
  const std::string cmd = "/usr/bin/python3 " + std::string(FLEXDEM_SOURCE_DIR) +
                          "/scripts/plot_bending.py " + (dir / "out").string() + " > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  for (const char* f : {"force_displacement.png", "stress_strain.png", "force_network.png",
                        "positions_xz.png"}) {
    ASSERT_TRUE(fs::exists(dir / "out" / f)) << f;
    EXPECT_GT(fs::file_size(dir / "out" / f), 1000u) << f;
  }
}

TEST_F(BendBadInput, a_beyond_half_the_span_is_rejected) {
  const Result r = bend("span = \"1 mm\"\na = \"0.6 mm\"\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("0 < a <= L/2"), std::string::npos) << r.output;
  EXPECT_FALSE(output_exists());
}

TEST_F(BendBadInput, overlapping_upper_cylinders_are_rejected) {
  const Result r = bend("span = \"1 mm\"\na = \"0.45 mm\"\nr_load = \"100 um\"\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("upper cylinders"), std::string::npos) << r.output;
  EXPECT_FALSE(output_exists());
}

TEST_F(BendBadInput, span_longer_than_the_beam_is_rejected) {
  const Result r = bend("span = \"3.6 mm\"\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("longer than the beam"), std::string::npos) << r.output;
  EXPECT_FALSE(output_exists());
}

TEST_F(BendBadInput, non_positive_loading_speed_is_rejected) {
  const Result r = bend("span = \"1 mm\"\nv_load = 0\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'test.v_load' = 0"), std::string::npos) << r.output;
  EXPECT_FALSE(output_exists());
}

TEST_F(BendBadInput, fit_window_outside_the_recorded_curve_is_rejected) {
  const Result r = bend("span = \"1 mm\"\nfit_window = [0.5, 1.5]\n");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("test.fit_window"), std::string::npos) << r.output;
  EXPECT_FALSE(output_exists());
}

}  // namespace

// flexdem run takes [strength] like flexdem bend: the pressed lattice beam of the example breaks
// bonds, and the run writes breaks.csv, the two failure columns of series.csv, and the count in
// summary.json.
TEST_F(CliBadInput, run_with_strengths_breaks_bonds_and_records_them) {
  const Result r = run("run " + std::string(FLEXDEM_SOURCE_DIR) + "/examples/lattice-beam.toml -o " +
                       (dir / "out").string() +
                       " --set run.duration=30us --set output.vtk_every=0"
                       " --set strength.distribution=constant --set strength.sigma_c=5MPa"
                       " --set strength.tau_c=5MPa");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string breaks = flexdem::testing::slurp(dir / "out" / "breaks.csv");
  ASSERT_EQ(breaks.rfind("step,time_s,id_i,id_j,", 0), 0u) << breaks.substr(0, 200);
  const auto lines = std::count(breaks.begin(), breaks.end(), '\n');
  EXPECT_GT(lines, 1) << "no bond broke:\n" << r.output;
  const std::string series = flexdem::testing::slurp(dir / "out" / "series.csv");
  EXPECT_NE(series.find(",broken_bonds,fracture_J\n"), std::string::npos);
  const std::string summary = flexdem::testing::slurp(dir / "out" / "summary.json");
  EXPECT_NE(summary.find("\"n_broken_bonds\": " + std::to_string(lines - 1)), std::string::npos)
      << summary;
  // Its final state, run again without a [strength] table, keeps the strengths it carries
  // (strength.distribution given: "none" makes them unbreakable).
  const std::string again = "run " + (dir / "out2" / "in.toml").string();
  fs::create_directories(dir / "out2");
  std::ofstream(dir / "out2" / "in.toml")
      << "[particles]\nsource = \"file\"\nfile = \"" << (dir / "out" / "final.state").string()
      << "\"\n[run]\nsteps = 2\n";
  Result r2 = run(again + " -o " + (dir / "out2" / "a").string());
  ASSERT_EQ(r2.status, 0) << r2.output;
  EXPECT_NE(flexdem::testing::slurp(dir / "out2" / "a" / "final.state").find(" 5e+06 5e+06 "),
            std::string::npos);
  r2 = run(again + " -o " + (dir / "out2" / "b").string() + " --set strength.distribution=none");
  ASSERT_EQ(r2.status, 0) << r2.output;
  EXPECT_EQ(flexdem::testing::slurp(dir / "out2" / "b" / "final.state").find(" 5e+06 5e+06 "),
            std::string::npos);
}
