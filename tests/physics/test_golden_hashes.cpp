// Machine independence (issue "The reference specimen's structure", "Machine independence"): a
// small generation and a short bend on it end in the state hashes recorded in
// tests/data/golden/expected.txt, on 1 and 2 threads. The hashes were recorded on one machine;
// they must come out the same on every x86-64 machine and with every build preset (release, ci,
// debug, asan, and the portable x86-64-v2 build that .ci/run checks with scripts/golden-check),
// because flexdem compiles without FMA contraction (CMakeLists.txt) and takes its elementary
// functions from core/portable_math.hpp rather than from the CPU-dependent libm.
// The static bend of the golden lattice beam (static-lattice.toml) with each linear solver ends in
// its recorded hash and E too, on one thread (scripts/golden-check also runs 2 threads and 2 MPI
// ranks); its solves go through OpenBLAS, whose kernel is pinned as the script pins it.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <fstream>
#include <sstream>
#include <string>

#include "support/temp_dir.hpp"
#include "support/cli.hpp"

namespace fs = std::filesystem;
using flexdem::testing::run_flexdem;
using flexdem::testing::slurp;

namespace {

const fs::path kGolden = fs::path(FLEXDEM_TEST_DATA_DIR) / "golden";

std::string recorded(const std::string& what) {
  std::ifstream in(kGolden / "expected.txt");
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string key, hash;
    if (ls >> key >> hash && key == what) return hash;
  }
  return "(not recorded)";
}

std::string hash_in(const fs::path& json) {
  const std::string s = slurp(json);
  const std::string key = "\"state_hash\": \"";
  const auto at = s.find(key);
  return at == std::string::npos ? "(no state_hash in " + json.string() + ")"
                                 : s.substr(at + key.size(), 16);
}

void expect_golden(int threads) {
  const fs::path out = flexdem::test::temp_dir("flexdem-golden-" + std::to_string(threads));
  fs::remove_all(out);
  const auto r = run_flexdem("bend " + (kGolden / "bend.toml").string() + " -o " + out.string() +
                             " --threads " + std::to_string(threads));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(hash_in(out / "specimen" / "summary.json"), recorded("generate"))
      << "the golden generation's state hash changed";
  EXPECT_EQ(hash_in(out / "result.json"), recorded("bend"))
      << "the golden bend's state hash changed";
  fs::remove_all(out);
}

std::string e_in(const fs::path& json) {
  const std::string s = slurp(json);
  const std::string key = "\"E_Pa\": ";
  const auto at = s.find(key);
  if (at == std::string::npos) return "(no E_Pa in " + json.string() + ")";
  const auto from = at + key.size();
  return s.substr(from, s.find(',', from) - from);
}

// Sets an environment variable for the flexdem runs of one test and puts back what was there.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    setenv(name, value, 1);
  }
  ~ScopedEnv() {
    if (old_)
      setenv(name_, old_->c_str(), 1);
    else
      unsetenv(name_);
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
  std::optional<std::string> old_;
};

void expect_static_golden(const std::string& method) {
  // OpenBLAS picks its kernel for the CPU at load time and the kernels differ in the last bits
  // (expected.txt); the recorded hashes are those of its Haswell kernel.
  const ScopedEnv blas("OPENBLAS_CORETYPE", "Haswell");
  const fs::path out = flexdem::test::temp_dir("flexdem-golden-static-" + method);
  fs::remove_all(out);
  const auto r = run_flexdem("bend " + (kGolden / "static-lattice.toml").string() + " -o " +
                             out.string() + " --threads 1 --set test.linear_solver=" + method);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(hash_in(out / "result.json"), recorded("static-" + method))
      << "the golden static bend's state hash changed (" << method << ")";
  EXPECT_EQ(e_in(out / "result.json"), recorded("static-" + method + ".E_Pa"))
      << "the golden static bend's E changed (" << method << ")";
  fs::remove_all(out);
}

}  // namespace

TEST(GoldenHashes, small_generation_and_short_bend_reproduce_the_recorded_hashes_on_one_thread) {
  expect_golden(1);
}

TEST(GoldenHashes, small_generation_and_short_bend_reproduce_the_recorded_hashes_on_two_threads) {
  expect_golden(2);
}

TEST(GoldenHashes, static_bend_of_the_lattice_beam_with_the_factor_reproduces_the_recorded_hash) {
  expect_static_golden("cholesky");
}

TEST(GoldenHashes, static_bend_of_the_lattice_beam_with_cg_gamg_reproduces_the_recorded_hash) {
  expect_static_golden("cg-gamg");
}
