// `flexdem generate` end to end on a small specimen: bounds, bond list, reproducibility, and the
// bad-input messages (issue "Specimen generator").
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "support/temp_dir.hpp"
#include "io/state_file.hpp"

#include "support/cli.hpp"

namespace {

namespace fs = std::filesystem;

using Result = flexdem::testing::CliResult;

Result run(const std::string& args) { return flexdem::testing::run_flexdem(args); }

std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// 300 particles of the default PSD in a small cube at solid fraction 0.55 (a cube this small is
// dominated by its walls, which jam it well below the reference beam's 0.588).
constexpr const char* kSmall = R"(
seed = 7
threads = 1
[specimen]
n = 300
box = ["192 um", "192 um", "192 um"]
solid_volume = 3.9e-12
shell = "6 um"
)";

class Generate : public ::testing::Test {
 protected:
  static fs::path dir;
  static Result first;
  static void SetUpTestSuite() {
    dir = flexdem::test::temp_dir("flexdem-generate-test");
    fs::remove_all(dir);
    fs::create_directories(dir);
    std::ofstream(dir / "small.toml") << kSmall;
    first = run("generate " + (dir / "small.toml").string() + " -o " + (dir / "a").string());
  }
  static void TearDownTestSuite() { fs::remove_all(dir); }
  Result generate(const std::string& extra, const std::string& out) {
    return run("generate " + (dir / "small.toml").string() + " -o " + (dir / out).string() + " " +
               extra);
  }
};
fs::path Generate::dir;
Result Generate::first;

TEST_F(Generate, small_specimen_meets_the_overlap_and_force_bounds) {
  ASSERT_EQ(first.status, 0) << first.output;
  const auto f = flexdem::io::read_state((dir / "a" / "specimen.state").string());
  ASSERT_EQ(f.particles.size(), 300u);
  const auto& p = f.particles;
  double worst = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double d = std::sqrt(std::pow(p.x[j] - p.x[i], 2) + std::pow(p.y[j] - p.y[i], 2) +
                                 std::pow(p.z[j] - p.z[i], 2));
      worst = std::max(worst, (p.radius[i] + p.radius[j] - d) / std::min(p.radius[i], p.radius[j]));
    }
  EXPECT_LE(worst, 1e-4);
  for (const char* k : {"\"n_bonds\"", "\"packing_density_bulk\"", "\"max_residual_force_N\"",
                        "\"d50_3_m\"", "\"wall_time_s\"", "\"bounds_met\": true"})
    EXPECT_NE(slurp(dir / "a" / "summary.json").find(k), std::string::npos) << k;
}

TEST_F(Generate, bond_list_equals_brute_force_search_of_overlapping_contact_radii) {
  ASSERT_EQ(first.status, 0) << first.output;
  const auto f = flexdem::io::read_state((dir / "a" / "specimen.state").string());
  const auto& p = f.particles;
  std::vector<std::pair<std::int64_t, std::int64_t>> brute, listed;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (p.id[i] >= p.id[j]) continue;
      const double d = std::sqrt(std::pow(p.x[j] - p.x[i], 2) + std::pow(p.y[j] - p.y[i], 2) +
                                 std::pow(p.z[j] - p.z[i], 2));
      if (p.contact_radius[i] + p.contact_radius[j] - d >= 0) brute.emplace_back(p.id[i], p.id[j]);
    }
  std::sort(brute.begin(), brute.end());
  for (std::size_t k = 0; k < f.bonds.size(); ++k) listed.emplace_back(f.bonds.parallel().id_i[k], f.bonds.parallel().id_j[k]);
  EXPECT_GT(brute.size(), 300u);
  EXPECT_EQ(listed, brute);
}

TEST_F(Generate, same_seed_gives_a_bit_identical_specimen_and_another_seed_a_different_one) {
  ASSERT_EQ(first.status, 0) << first.output;
  const Result again = generate("", "b");
  ASSERT_EQ(again.status, 0) << again.output;
  // The files record the git commit and version but nothing time-dependent: bytes must match.
  EXPECT_EQ(slurp(dir / "a" / "specimen.state"), slurp(dir / "b" / "specimen.state"));
  const Result other = generate("--set seed=8", "c");
  ASSERT_EQ(other.status, 0) << other.output;
  EXPECT_NE(slurp(dir / "a" / "specimen.state"), slurp(dir / "c" / "specimen.state"));
}

TEST_F(Generate, specimen_is_bit_identical_on_one_and_two_threads) {
  ASSERT_EQ(first.status, 0) << first.output;  // threads = 1 in the config
  const Result two = generate("--set threads=2", "two_threads");
  ASSERT_EQ(two.status, 0) << two.output;
  EXPECT_EQ(slurp(dir / "a" / "specimen.state"), slurp(dir / "two_threads" / "specimen.state"));
}

TEST_F(Generate, imported_csv_packing_is_measured_and_bonded_like_a_generated_one) {
  ASSERT_EQ(first.status, 0) << first.output;
  const auto f = flexdem::io::read_state((dir / "a" / "specimen.state").string());
  const auto order = f.particles.index_by_id_sorted();
  {
    std::ofstream csv(dir / "packing.csv");
    csv << "x_um,y_um,z_um,r_um\n";
    csv.precision(17);
    for (auto k : order)
      csv << f.particles.x[k] * 1e6 << "," << f.particles.y[k] * 1e6 << "," << f.particles.z[k] * 1e6
          << "," << f.particles.radius[k] * 1e6 << "\n";
  }
  std::ofstream(dir / "import.toml") << "[specimen]\nsource = \"csv\"\nshell = \"6 um\"\n"
                                     << "[import]\nfile = \"packing.csv\"\nlength_unit = \"um\"\n";
  const Result r = run("generate " + (dir / "import.toml").string() + " -o " + (dir / "imp").string());
  ASSERT_EQ(r.status, 0) << r.output;
  const auto g = flexdem::io::read_state((dir / "imp" / "specimen.state").string());
  ASSERT_EQ(g.particles.size(), f.particles.size());
  // Same packing (shifted to its envelope's centre), same contact radii: the same bonds, with ids
  // given by row order = the original id order.
  ASSERT_EQ(g.bonds.size(), f.bonds.size());
  for (std::size_t k = 0; k < g.bonds.size(); ++k) {
    EXPECT_EQ(f.particles.id[order[static_cast<std::size_t>(g.bonds.parallel().id_i[k])]], f.bonds.parallel().id_i[k]);
    EXPECT_EQ(f.particles.id[order[static_cast<std::size_t>(g.bonds.parallel().id_j[k])]], f.bonds.parallel().id_j[k]);
  }
  std::ofstream(dir / "bad.csv") << "1,2,3,4\n1,2,x,4\n";
  std::ofstream(dir / "bad.toml") << "[specimen]\nsource = \"csv\"\n[import]\nfile = \"bad.csv\"\n";
  const Result bad = run("generate " + (dir / "bad.toml").string() + " -o " + (dir / "bad").string());
  EXPECT_EQ(bad.status, 2) << bad.output;
  EXPECT_NE(bad.output.find("bad.csv:2"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(dir / "bad"));
}

/// The number after "key": (the first entry of an array) in a JSON text; NaN when absent.
double json_number(const std::string& text, const std::string& key, int entry = 0) {
  std::size_t at = text.find("\"" + key + "\": ");
  if (at == std::string::npos) return std::nan("");
  at += key.size() + 4;
  if (text[at] == '[') ++at;
  for (int k = 0; k < entry; ++k) at = text.find(',', at) + 1;
  return std::strtod(text.c_str() + at, nullptr);
}

TEST_F(Generate, summary_reports_the_bulk_and_surface_coordination_and_the_bond_fabric) {
  ASSERT_EQ(first.status, 0) << first.output;
  const std::string j = slurp(dir / "a" / "summary.json");
  const double cn = json_number(j, "coordination_number");
  const double inner = json_number(j, "coordination_number_inner");
  const double surface = json_number(j, "coordination_number_surface");
  const double n_inner = json_number(j, "n_particles_inner");
  const double n_surface = json_number(j, "n_particles_surface");
  // The walls loosen the layer next to them: fewer bonds per particle there than in the bulk.
  EXPECT_GT(inner, surface);
  EXPECT_GT(inner, cn);
  EXPECT_LT(surface, cn);
  EXPECT_GT(n_inner, 10);
  EXPECT_EQ(n_inner + n_surface, 300);
  // The overall value is the particle-weighted mean of the two regions.
  EXPECT_NEAR((inner * n_inner + surface * n_surface) / 300, cn, 1e-4 * cn);
  const double margin = 1.5 * json_number(j, "d50_3_m");  // both to 6 digits
  EXPECT_NEAR(json_number(j, "inner_margin_m"), margin, 1e-5 * margin);
  double sum_e = 0, sum_d = 0;
  for (int k = 0; k < 3; ++k) {
    const double e = json_number(j, "fabric_eigenvalues", k);
    EXPECT_GT(e, 0.2) << k;  // a random packing is nearly isotropic
    EXPECT_LT(e, 0.5) << k;
    if (k > 0) {
      EXPECT_LE(e, json_number(j, "fabric_eigenvalues", k - 1));
    }
    sum_e += e;
    sum_d += json_number(j, "fabric_xx_yy_zz", k);
  }
  EXPECT_NEAR(sum_e, 1.0, 1e-5);  // the trace of <n n>
  EXPECT_NEAR(sum_d, 1.0, 1e-5);
  // Bonds join pairs whose 6 um shells overlap: gaps between 0 and 12 um.
  const double gap = json_number(j, "bond_gap_mean_m");
  EXPECT_GT(gap, 0);
  EXPECT_LT(gap, 12e-6);
  const std::string st = slurp(dir / "a" / "structure.json");
  for (const char* k : {"\"density_profile_y\"", "\"density_profile_z\"", "\"rdf\"",
                        "\"bond_gaps\"", "\"fabric\""})
    EXPECT_NE(st.find(k), std::string::npos) << k;
  EXPECT_EQ(json_number(st, "n_bonds"), json_number(j, "n_bonds"));
  EXPECT_NE(first.output.find("coordination_number_inner"), std::string::npos);
  EXPECT_NE(first.output.find("plot_structure.py"), std::string::npos);
}

TEST_F(Generate, info_prints_the_specimen_statistics_and_its_voigt_bound) {
  ASSERT_EQ(first.status, 0) << first.output;
  const Result r = run("info " + (dir / "a" / "specimen.state").string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("300 particles"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("E_voigt = "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("solid fraction"), std::string::npos) << r.output;
  for (const char* k : {"coordination number", "inner (", "bond fabric <n n>: eigenvalues",
                        "solid fraction in slabs", "bonded surface gaps: mean"})
    EXPECT_NE(r.output.find(k), std::string::npos) << k << "\n" << r.output;
}

struct BadCase {
  const char* set;
  const char* message;
};

TEST_F(Generate, every_bad_input_is_reported_before_any_work) {
  const BadCase cases[] = {
      {"--set specimen.n=0", "'specimen.n' = 0"},
      {"--set specimen.solid_volume=1e-9", "is not smaller than the box volume"},
      {"--set specimen.shell=20um", "'specimen.shell'"},
      {"--set specimen.n=10 --set specimen.solid_volume=0 "
       "--set 'specimen.box=[\"236 um\", \"235 um\", \"25 um\"]'",
       "smaller than the largest particle"},
      {"--set psd.kind=table --set 'psd.table_d=[\"20 um\", \"30 um\", \"40 um\"]' "
       "--set 'psd.table_Q3=[0, 0.6, 0.5]'",
       "not monotone"},
      {"--set generation.procedure=study",
       "key 'generation.procedure' = \"study\": must be one of \"soft_shells\", \"dynamic\""},
      {"--set generation.shell_modulus=0", "key 'generation.shell_modulus' = 0 Pa is out of range"},
      {"--set psd.sigma_ln=1.5", "key 'psd.sigma_ln' = 1.5 is out of range: must be <= 1"},
      {"--set generation.walls=none", "key 'generation.walls' = \"none\""},
      {"--set generation.dynamic_restitution=0", "key 'generation.dynamic_restitution' = 0"},
      {"--set bond.target_bonds=-3", "key 'bond.target_bonds' = -3"},
  };
  int k = 0;
  for (const BadCase& c : cases) {
    const std::string out = "bad" + std::to_string(k++);
    const Result r = generate(c.set, out);
    EXPECT_EQ(r.status, 2) << c.set << "\n" << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.set << "\n" << r.output;
    EXPECT_FALSE(fs::exists(dir / out)) << "no output may be written for " << c.set;
  }
}

}  // namespace
