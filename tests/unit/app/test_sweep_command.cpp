// `flexdem sweep`: every case's config is checked before any case runs, and the tables and plots
// are written (docs/sweep.md; the sweep file itself: test_sweep_file.cpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "support/temp_dir.hpp"
#include "app/sweep_command.hpp"
#include "core/errors.hpp"
#include "support/cli.hpp"
#include "support/static_fracture_beam.hpp"
#include "support/sweep_csv.hpp"

namespace {

namespace fs = std::filesystem;
using flexdem::testing::run_flexdem;

// A lattice beam small enough that each case takes a fraction of a second; the physics of the
// test does not matter here, only the bookkeeping.
constexpr const char* kBase = R"(
[specimen]
source = "lattice"
[lattice]
n = [41, 4, 4]
[test]
span = "1.1 mm"
dz_max = "0.2 um"
v_load = "20 mm/s"
density_scale = 100
[run]
record_every = 20
)";

fs::path make_dir(const std::string& name) {
  const fs::path d = flexdem::test::temp_dir("flexdem-sweep-test-" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  std::ofstream(d / "base.toml") << kBase;
  return d;
}

std::string write_sweep(const fs::path& d, const std::string& text) {
  std::ofstream(d / "sweep.toml") << text;
  return (d / "sweep.toml").string();
}

TEST(SweepCommand, a_bad_key_or_value_in_any_case_stops_the_sweep_before_it_runs) {
  const fs::path d = make_dir("badcase");
  const std::string f = write_sweep(d, R"(
base = "base.toml"
[[param]]
key = "bond.kn"
values = [1e15, -1]
)");
  const auto r = run_flexdem("sweep " + f + " -o " + (d / "out").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("case 2"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("bond.kn"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "out"));
  const std::string g = write_sweep(d, R"(
base = "base.toml"
[[param]]
key = "bond.kkn"
values = [1e15]
)");
  const auto r2 = run_flexdem("sweep " + g + " -o " + (d / "out").string());
  EXPECT_EQ(r2.status, 2);
  EXPECT_NE(r2.output.find("unknown key 'bond.kkn'"), std::string::npos) << r2.output;
}

TEST(SweepCommand, writes_a_row_per_case_the_markdown_table_and_the_plots) {
  const fs::path d = make_dir("run");
  const std::string f = write_sweep(d, R"(
base = "base.toml"
set = ["output.plots=false"]
[[param]]
key = "bond.kn"
values = [5e14, 1e15]
[[param]]
key = "test.a"
values = ["0.35 mm", "auto"]
)");
  const auto dry = run_flexdem("sweep " + f + " -o " + (d / "out").string() + " --dry-run");
  EXPECT_EQ(dry.status, 0) << dry.output;
  EXPECT_NE(dry.output.find("case04_kn-1e15_a-auto"), std::string::npos) << dry.output;
  EXPECT_FALSE(fs::exists(d / "out"));

  const auto r = run_flexdem("sweep " + f + " -o " + (d / "out").string() + " --threads 1");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto rows = flexdem::testing::read_sweep_csv((d / "out" / "sweep.csv").string());
  ASSERT_EQ(rows.size(), 4u);
  for (const auto& row : rows) {
    EXPECT_EQ(row.at("status"), "ok");
    EXPECT_TRUE(fs::exists(d / "out" / row.at("dir") / "result.json"));
    EXPECT_TRUE(std::isfinite(std::stod(row.at("E_Pa"))));  // too brief to be quasi-static
  }
  EXPECT_EQ(rows[1].at("test.a"), "auto");
  EXPECT_EQ(rows[1].at("test"), "3-point");
  EXPECT_EQ(rows[0].at("test"), "4-point");
  EXPECT_DOUBLE_EQ(std::stod(rows[2].at("bond.kn_SI")), 1e15);
  std::ifstream md(d / "out" / "sweep.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("| case | bond.kn | test.a | E (GPa)"), std::string::npos) << text;
  EXPECT_TRUE(fs::exists(d / "out" / "force_displacement_all.png"));
  EXPECT_TRUE(fs::exists(d / "out" / "E_vs_bond_kn.png"));
  EXPECT_TRUE(fs::exists(d / "out" / "E_vs_test_a.png"));
  // An existing output directory is not overwritten without --force.
  const auto again = run_flexdem("sweep " + f + " -o " + (d / "out").string());
  EXPECT_NE(again.status, 0);
  EXPECT_NE(again.output.find("--force"), std::string::npos) << again.output;
}

// sweep.csv without the wall-time column (the last but one).
std::string without_wall_time(const fs::path& csv) {
  std::ifstream in(csv);
  std::string out, line;
  while (std::getline(in, line)) {
    auto f = flexdem::testing::split_csv_line(line);
    if (f.size() >= 2) f.erase(f.end() - 2);
    for (const auto& x : f) out += x + ",";
    out += "\n";
  }
  return out;
}

TEST(SweepCommand, an_interrupted_sweep_resumes_where_it_stopped_and_ends_as_an_uninterrupted_one) {
  const fs::path d = make_dir("resume");
  const std::string f = write_sweep(d, R"(
base = "base.toml"
set = ["output.plots=false", "checkpoint.every_wall=0"]
[[param]]
key = "bond.kn"
values = [5e14, 1e15]
)");
  const auto straight = run_flexdem("sweep " + f + " -o " + (d / "straight").string());
  ASSERT_EQ(straight.status, 0) << straight.output;
  // Every case stops (with a checkpoint) at step 60; two resumes finish the sweep.
  const std::string out = (d / "split").string();
  const auto first = run_flexdem("sweep " + f + " -o " + out + " --set checkpoint.stop_at_step=60");
  ASSERT_EQ(first.status, 75) << first.output;
  EXPECT_NE(first.output.find("flexdem resume " + out), std::string::npos) << first.output;
  const auto second = run_flexdem("resume " + out);
  ASSERT_EQ(second.status, 75) << second.output;  // case 1 done, case 2 stopped at step 60
  const auto third = run_flexdem("resume " + out);
  ASSERT_EQ(third.status, 0) << third.output;
  EXPECT_NE(third.output.find("finished before"), std::string::npos) << third.output;
  EXPECT_EQ(without_wall_time(d / "straight" / "sweep.csv"), without_wall_time(fs::path(out) / "sweep.csv"));
}

// A static case keeps no checkpoint: a sweep interrupted in one says so, names the case, keeps
// the cases before it in sweep.csv, and its resume solves that case anew.
TEST(SweepCommand, a_sweep_interrupted_in_a_static_case_says_that_resuming_solves_it_anew) {
  const fs::path d = make_dir("static-sigint");
  // Case 1 is solved in 5 increments; case 2's 20,000 (about 100 s) are still running when the
  // signal comes.
  const std::string f = write_sweep(d, R"(
base = "base.toml"
set = ["output.plots=false", "test.solver=static"]
[[param]]
key = "test.increments"
values = [5, 20000]
)");
  const std::string out = (d / "out").string(), log = (d / "out.log").string();
  const pid_t pid =
      flexdem::testing::spawn_flexdem({"sweep", f, "-o", out, "--threads", "1"}, log);
  ASSERT_GT(pid, 0);
  auto slurp = [&] {
    std::ifstream in(log);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  // The second case's directory is the one written second; its CSV means it is solving.
  fs::path second;
  for (int k = 0; k < 6000 && second.empty(); ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!fs::exists(out)) continue;
    for (const auto& e : fs::directory_iterator(out))
      if (e.is_directory() && fs::exists(e.path() / "result.json")) {
        for (const auto& o : fs::directory_iterator(out))
          if (o.is_directory() && o.path() != e.path() &&
              o.path().filename().string().rfind("specimen", 0) != 0)
            second = o.path();
      }
  }
  ASSERT_FALSE(second.empty()) << slurp();
  const int st = flexdem::testing::sigint_once_exists(pid, second / "force_displacement.csv", 300000);
  ASSERT_TRUE(WIFEXITED(st)) << slurp();
  EXPECT_EQ(WEXITSTATUS(st), 130) << slurp();
  const std::string text = slurp();
  EXPECT_NE(text.find("interrupted (SIGINT) in case 2 of 2"), std::string::npos) << text;
  EXPECT_NE(text.find("resuming solves this case anew"), std::string::npos) << text;
  EXPECT_NE(text.find("flexdem resume " + out), std::string::npos) << text;
  EXPECT_EQ(text.find("a checkpoint and everything recorded so far"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(second / "result.json"));
  const auto rows = flexdem::testing::read_sweep_csv((fs::path(out) / "sweep.csv").string());
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].at("status"), "ok");
  EXPECT_NE(rows[1].at("status"), "ok");
}

// Fracture statistics (docs/failure.md): a sweep over the bend config's `seed` regenerates the
// specimen per value (its own generation seed) and draws other strengths, and tabulates the
// flexural strengths with their Weibull fit.
TEST(SweepCommand, a_sweep_over_seed_generates_one_specimen_per_value_and_fits_weibull_to_the_strengths) {
  const fs::path d = make_dir("weibull");
  // The default (reference) size distribution.
  std::ofstream(d / "generator.toml") << "[specimen]\nn = 420\nsolid_volume = 6.55e-12\n"
                                         "box = [\"0.65 mm\", \"140 um\", \"140 um\"]\n";
  std::ofstream(d / "bend.toml") << R"(
[specimen]
source = "generate"
generator = "generator.toml"
[strength]
distribution = "normal"
sigma_c = "5 MPa"
tau_c = "5 MPa"
[test]
span = "0.55 mm"
dz_max = "0.05 um"
density_scale = 100
[output]
plots = false
[run]
record_every = 20
)";
  const std::string f = write_sweep(d, "base = \"bend.toml\"\n[[param]]\nkey = \"seed\"\n"
                                       "values = [3, 4, 5]\n");
  const auto r = run_flexdem("sweep " + f + " -o " + (d / "out").string() + " --threads 1");
  ASSERT_EQ(r.status, 0) << r.output;
  // One specimen per seed, generated with that seed.
  for (int k = 1; k <= 3; ++k) {
    const fs::path summary = d / "out" / ("specimen0" + std::to_string(k)) / "summary.json";
    ASSERT_TRUE(fs::exists(summary)) << summary;
    std::ifstream in(summary);
    const std::string t((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(t.find("\"seed\": " + std::to_string(k + 2)), std::string::npos) << t;
  }
  const auto rows = flexdem::testing::read_sweep_csv((d / "out" / "sweep.csv").string());
  ASSERT_EQ(rows.size(), 3u);
  std::vector<double> sf;
  for (const auto& row : rows) {
    ASSERT_EQ(row.at("status"), "ok");
    sf.push_back(std::stod(row.at("flexural_strength_Pa")));
    EXPECT_GT(sf.back(), 0);
  }
  EXPECT_NE(sf[0], sf[1]);
  EXPECT_NE(sf[1], sf[2]);
  std::ifstream md(d / "out" / "sweep.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("## Flexural strength"), std::string::npos) << text;
  EXPECT_NE(text.find("Weibull fit (maximum likelihood as in ASTM C1239"), std::string::npos) << text;
  EXPECT_TRUE(fs::exists(d / "out" / "weibull.json"));
  EXPECT_TRUE(fs::exists(d / "out" / "weibull.png"));
}

// Strength draws on one specimen (docs/static-fracture.md, "Strength draws on one specimen"): a
// static sweep over strength.seed takes the equilibria before a case's first break from the
// cases before it, and each case's peak is the one it has run alone.
TEST(SweepCommand, static_strength_draws_on_one_specimen_reuse_the_elastic_path_of_the_cases_before) {
  const fs::path d = make_dir("strength-draws");
  std::ofstream(d / "bend.toml") << flexdem::testing::kStaticFractureBeam;
  const std::string f = write_sweep(d, "base = \"bend.toml\"\nset = [\"output.plots=false\"]\n"
                                       "[[param]]\nkey = \"strength.seed\"\nvalues = [1, 2, 3]\n");
  const auto r = run_flexdem("sweep " + f + " -o " + (d / "out").string() + " --threads 1");
  ASSERT_EQ(r.status, 0) << r.output;
  auto key = [](const fs::path& json, const std::string& k) {
    std::ifstream in(json);
    const std::string t((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t at = t.find("\"" + k + "\": ");
    EXPECT_NE(at, std::string::npos) << k << " in " << t;
    return at == std::string::npos ? -1.0 : std::stod(t.substr(at + k.size() + 4));
  };
  const auto rows = flexdem::testing::read_sweep_csv((d / "out" / "sweep.csv").string());
  ASSERT_EQ(rows.size(), 3u);
  std::vector<fs::path> cases;
  for (const auto& e : fs::directory_iterator(d / "out"))
    if (e.is_directory() && e.path().filename().string().rfind("case", 0) == 0) cases.push_back(e.path());
  std::sort(cases.begin(), cases.end());
  ASSERT_EQ(cases.size(), 3u);
  EXPECT_EQ(key(cases[0] / "result.json", "equilibria_reused"), 0);
  EXPECT_GT(key(cases[1] / "result.json", "equilibria_reused") + key(cases[2] / "result.json", "equilibria_reused"), 0);
  // The second draw alone.
  const auto one = run_flexdem("bend " + (d / "bend.toml").string() + " -o " + (d / "alone").string() +
                               " --threads 1 --set strength.seed=2 --set output.plots=false");
  ASSERT_EQ(one.status, 0) << one.output;
  const double f_alone = key(d / "alone" / "result.json", "F_max_N");
  EXPECT_NEAR(key(cases[1] / "result.json", "F_max_N"), f_alone, 1e-6 * f_alone);
  EXPECT_EQ(key(cases[1] / "result.json", "n_broken_bonds"), key(d / "alone" / "result.json", "n_broken_bonds"));
}

}  // namespace
