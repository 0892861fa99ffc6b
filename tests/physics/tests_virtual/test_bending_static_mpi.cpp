// The quasi-static bending test on two MPI processes (issue 13; docs/static-solver.md): each rank
// owns a slab of the beam along x, PETSc solves across both, and the modulus and the
// force-displacement curve are those of one process within the solver's tolerance. Only rank 0
// writes the outputs and prints. Skipped, with a message, where mpirun is not installed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>  // environ

#include "support/cli.hpp"
#include "support/temp_dir.hpp"
#include "tests_virtual/bend_run.hpp"

namespace flexdem {
namespace {

namespace fs = std::filesystem;
using flexdem::testing::run_flexdem;

// A jittered lattice beam (not the exact lattice: the slabs then cut an
// irregular bond network), in 3-point bending with the static solver.
constexpr const char* kConfig = R"(
[specimen]
source = "lattice"
[lattice]
n = [61, 5, 5]
jitter = 0.02
[test]
span = "1.7 mm"
dz_max = "0.5 um"
solver = "static"
increments = 6
[output]
plots = false
)";

// The same beam with a fifth of its neighbours unbonded (bonds only up to a 2.5 um gap) and a
// load large enough for a contact margin of about 3 um: hundreds of unbonded pairs are contact
// candidates, which a slab must hold with their partners.
constexpr const char* kCandidateConfig = R"(
[specimen]
source = "lattice"
[lattice]
n = [61, 5, 5]
jitter = 0.02
[bond]
lattice_max_gap = "2.5 um"
[test]
span = "1.7 mm"
dz_max = "2.5 um"
solver = "static"
increments = 6
linear_solver = "cg-gamg"
[output]
plots = false
)";

bool have_mpirun() { return std::system("command -v mpirun > /dev/null 2>&1") == 0; }

// `env -u NAME ...` for every Open MPI and PMIx variable of this process. Tests before this one
// in the same process may have started MPI (PETSc's initialisation), which leaves such variables
// behind; an mpirun that inherits them takes itself for part of that job and fails.
std::string without_mpi_environment() {
  std::string cmd = "env";
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string kv(*e);
    const std::string name = kv.substr(0, kv.find('='));
    for (const char* prefix : {"OMPI_", "PMIX_", "OPAL_", "PRTE_"})
      if (name.rfind(prefix, 0) == 0) {
        cmd += " -u " + name;
        break;
      }
  }
  return cmd + " ";
}

// Column `name` of a CSV file with a header row.
std::vector<double> csv_column(const fs::path& f, const std::string& name) {
  std::ifstream in(f);
  std::string line, cell;
  std::getline(in, line);
  std::stringstream hs(line);
  int col = -1;
  for (int k = 0; std::getline(hs, cell, ','); ++k)
    if (cell == name) col = k;
  std::vector<double> v;
  if (col < 0) return v;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    for (int k = 0; std::getline(ls, cell, ','); ++k)
      if (k == col) v.push_back(std::stod(cell));
  }
  return v;
}

int count(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// `flexdem ARGS` on two MPI ranks; its output, and its exit status in `status`.
std::string run_two_ranks(const std::string& args, int& status) {
  // --oversubscribe: a machine with fewer than two cores (or slots) still runs both ranks.
  const std::string mpi = without_mpi_environment() +
                          "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
                          "OMPI_MCA_rmaps_base_oversubscribe=1 mpirun -n 2 " +
                          std::string(FLEXDEM_BINARY) + " " + args + " 2>&1";
  std::FILE* p = popen(mpi.c_str(), "r");
  if (!p) {
    status = -1;
    return "popen failed";
  }
  std::string out;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  status = pclose(p);
  return out;
}

// `flexdem bend CFG -o DIR EXTRA` on two MPI ranks.
std::string run_two_ranks(const fs::path& cfg, const fs::path& dir, const std::string& extra,
                          int& status) {
  return run_two_ranks("bend " + cfg.string() + " -o " + dir.string() + " " + extra, status);
}

// The integer value of `"key": N` in a result.json; -1 where it is missing.
long long json_integer(const std::string& json, const std::string& key) {
  const std::size_t at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return -1;
  return std::stoll(json.substr(at + key.size() + 4));
}

// Column `col` of `file` in the two runs' directories: the same rows (at least `min_rows`), each
// within 1e-6 of the column's largest magnitude.
void expect_same_column(const fs::path& one, const fs::path& two, const std::string& file,
                        const std::string& col, std::size_t min_rows) {
  const std::vector<double> c1 = csv_column(one / file, col);
  const std::vector<double> c2 = csv_column(two / file, col);
  ASSERT_EQ(c1.size(), c2.size()) << file << ": " << col;
  ASSERT_GE(c1.size(), min_rows) << file << ": " << col;
  double cmax = 0;
  for (double v : c1) cmax = std::max(cmax, std::fabs(v));
  ASSERT_GT(cmax, 0.0) << file << ": " << col;
  for (std::size_t k = 0; k < c1.size(); ++k)
    EXPECT_NEAR(c2[k], c1[k], 1e-6 * cmax) << file << ": " << col << ", row " << k;
}

// `config` bent on one process into DIR/one and on two ranks into DIR/two (DIR a fresh temporary
// directory named after `tag`); the two-rank run's output in `out2`.
struct TwoRuns {
  fs::path tmp, one, two;
  std::string out2;
};
void run_one_and_two(const char* config, const std::string& tag, TwoRuns& r) {
  r.tmp = test::temp_dir(tag);
  fs::remove_all(r.tmp);
  fs::create_directories(r.tmp);
  const fs::path cfg = r.tmp / "beam.toml";
  std::ofstream(cfg) << config;
  r.one = r.tmp / "one", r.two = r.tmp / "two";
  const testing::CliResult r1 = run_flexdem("bend " + cfg.string() + " -o " + r.one.string());
  ASSERT_EQ(r1.status, 0) << r1.output;
  int status = 0;
  r.out2 = run_two_ranks(cfg, r.two, "", status);
  ASSERT_EQ(status, 0) << r.out2;
}

TEST(BendingStaticMpi, two_processes_give_the_modulus_and_curve_of_one_and_write_once) {
  if (!have_mpirun())
    GTEST_SKIP() << "mpirun is not installed (Debian: openmpi-bin, which scripts/install-deps "
                    "installs): the two-process check of the static solver is skipped";
  TwoRuns runs;
  ASSERT_NO_FATAL_FAILURE(run_one_and_two(kConfig, "bend_static_mpi", runs));
  const fs::path &one = runs.one, &two = runs.two;
  const std::string& out2 = runs.out2;

  const bending::Result e1 = bending::read_result((one / "result.json").string());
  const bending::Result e2 = bending::read_result((two / "result.json").string());
  // The solver's tolerance is 1e-8 of the support force; the modulus agrees to well within 1e-6.
  EXPECT_NEAR(e2.E_Pa, e1.E_Pa, 1e-6 * e1.E_Pa);
  const std::string json2 = testing::slurp(two / "result.json");
  EXPECT_NE(json2.find("\"processes\": 2"), std::string::npos) << json2;

  expect_same_column(one, two, "force_displacement.csv", "F_upper_N", 4);

  // Written once: one rank printed the result and the outputs line.
  EXPECT_EQ(count(out2, "E = "), 1) << out2;
  EXPECT_EQ(count(out2, "outputs in"), 1) << out2;
  fs::remove_all(runs.tmp);
}

// With an iterative method the run is distributed (quasi_static/slab.hpp): each rank holds only
// its slab of the beam and the ghosts its pairs reach, and rank 0 gathers the whole state back
// for the snapshots and the outputs. The modulus, the force-displacement and energy curves, the
// force network of the gathered state and the VTK files must be those of one process, every
// contact candidate must be found as on one process, and each rank must have held fewer
// particles than the beam has.
TEST(BendingStaticMpi, a_distributed_run_holds_a_slab_per_rank_and_gives_the_outputs_of_one) {
  if (!have_mpirun())
    GTEST_SKIP() << "mpirun is not installed (Debian: openmpi-bin, which scripts/install-deps "
                    "installs): the two-process check of the static solver is skipped";
  TwoRuns runs;
  ASSERT_NO_FATAL_FAILURE(run_one_and_two(kCandidateConfig, "bend_static_slab", runs));
  const fs::path &one = runs.one, &two = runs.two;

  const std::string json1 = testing::slurp(one / "result.json");
  const std::string json2 = testing::slurp(two / "result.json");
  constexpr long long kParticles = 61 * 5 * 5;
  EXPECT_EQ(json_integer(json1, "particles_held_max"), kParticles) << json1;
  const long long held = json_integer(json2, "particles_held_max");
  EXPECT_GT(held, kParticles / 2) << json2;  // the owned half and its ghosts
  EXPECT_LT(held, 3 * kParticles / 4) << json2;
  const long long candidates = json_integer(json1, "contact_candidates");
  EXPECT_GT(candidates, 100) << json1;
  EXPECT_EQ(json_integer(json2, "contact_candidates"), candidates) << json2;
  const bending::Result e1 = bending::read_result((one / "result.json").string());
  const bending::Result e2 = bending::read_result((two / "result.json").string());
  EXPECT_NEAR(e2.E_Pa, e1.E_Pa, 1e-6 * e1.E_Pa);

  for (const char* col : {"F_upper_N", "elastic_J"})
    expect_same_column(one, two, "force_displacement.csv", col, 4);
  // The force network of the gathered state, at every snapshot.
  for (const char* col : {"lower_N", "middle_N", "upper_N"})
    expect_same_column(one, two, "force_network.csv", col, 1);
  // The snapshots hold every particle: the same files, of the same size, as one process's.
  std::size_t snapshots = 0;
  for (const auto& f : fs::directory_iterator(one)) {
    const std::string name = f.path().filename().string();
    if (name.rfind("particles_", 0) != 0 && name.rfind("bonds_", 0) != 0) continue;
    ++snapshots;
    ASSERT_TRUE(fs::exists(two / name)) << name;
    EXPECT_EQ(fs::file_size(two / name), fs::file_size(f.path())) << name;
  }
  EXPECT_GE(snapshots, 2u);
  EXPECT_EQ(count(runs.out2, "E = "), 1) << runs.out2;
  fs::remove_all(runs.tmp);
}

// The breaks of a run's breaks.csv as "id_i,id_j,mode,event" rows, in order.
std::vector<std::string> break_rows(const fs::path& dir) {
  std::ifstream in(dir / "breaks.csv");
  std::vector<std::string> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    if (f.size() >= 12 && f[0] != "step") rows.push_back(f[2] + "," + f[3] + "," + f[7] + "," + f[11]);
  }
  return rows;
}

// To fracture (docs/static-fracture.md): the jittered beam with a constant strength, distributed
// over two slabs by the multigrid method. The same bonds break in the same events, in the same
// order, and the peak force agrees to 1e-6.
constexpr const char* kFractureConfig = R"(
[specimen]
source = "lattice"
[lattice]
n = [61, 5, 5]
jitter = 0.02
[strength]
distribution = "constant"
sigma_c = "15 MPa"
tau_c = "15 MPa"
[test]
span = "1.7 mm"
dz_max = "5 um"
fit_window = [0.02, 0.1]
increments = 4
solver = "static"
linear_solver = "cg-gamg"
[output]
plots = false
)";

TEST(BendingStaticMpi, to_fracture_two_processes_break_the_bonds_of_one_in_the_same_order) {
  if (!have_mpirun())
    GTEST_SKIP() << "mpirun is not installed (Debian: openmpi-bin, which scripts/install-deps "
                    "installs): the two-process check of the static solver is skipped";
  TwoRuns runs;
  ASSERT_NO_FATAL_FAILURE(run_one_and_two(kFractureConfig, "bend_static_fracture_mpi", runs));
  const std::vector<std::string> b1 = break_rows(runs.one), b2 = break_rows(runs.two);
  ASSERT_GT(b1.size(), 3u) << "the beam should break";
  EXPECT_EQ(b1, b2);
  const bending::Result e1 = bending::read_result((runs.one / "result.json").string());
  const bending::Result e2 = bending::read_result((runs.two / "result.json").string());
  ASSERT_TRUE(e1.fracture);
  EXPECT_NEAR(e2.F_max_N, e1.F_max_N, 1e-6 * e1.F_max_N);
  EXPECT_EQ(e2.n_broken_bonds, e1.n_broken_bonds);
  EXPECT_EQ(count(runs.out2, "fracture: "), 1) << runs.out2;
  fs::remove_all(runs.tmp);
}


// Stopped at a safe point with a checkpoint on two ranks (exit status 75) and resumed on two: the
// breaks of one uninterrupted process.
TEST(BendingStaticMpi, to_fracture_a_two_process_run_stops_with_a_checkpoint_and_resumes_on_two) {
  if (!have_mpirun())
    GTEST_SKIP() << "mpirun is not installed (Debian: openmpi-bin, which scripts/install-deps "
                    "installs): the two-process check of the static solver is skipped";
  TwoRuns runs;
  ASSERT_NO_FATAL_FAILURE(run_one_and_two(kFractureConfig, "bend_static_fracture_resume", runs));
  const fs::path split = runs.tmp / "split";
  int status = 0;
  const std::string first = run_two_ranks(runs.tmp / "beam.toml", split,
                                          "--set checkpoint.stop_at_step=20", status);
  ASSERT_TRUE(WIFEXITED(status)) << first;
  EXPECT_EQ(WEXITSTATUS(status), 75) << first;
  ASSERT_TRUE(fs::exists(split / "checkpoint.bin")) << first;
  EXPECT_FALSE(fs::exists(split / "result.json"));
  const std::string second = run_two_ranks("resume " + split.string(), status);
  ASSERT_EQ(status, 0) << second;
  const bending::Result e1 = bending::read_result((runs.one / "result.json").string());
  const bending::Result e2 = bending::read_result((split / "result.json").string());
  EXPECT_NEAR(e2.F_max_N, e1.F_max_N, 1e-6 * e1.F_max_N);
  EXPECT_EQ(e2.n_broken_bonds, e1.n_broken_bonds);
  EXPECT_EQ(break_rows(split), break_rows(runs.one));
  EXPECT_EQ(count(second, "fracture: "), 1) << second;
  fs::remove_all(runs.tmp);
}

}  // namespace
}  // namespace flexdem
