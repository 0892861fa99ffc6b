// Machine independence (issue "The reference specimen's structure", "Machine independence"): a
// small generation and a short bend on it end in the state hashes recorded in
// tests/data/golden/expected.txt, on 1 and 2 threads. The hashes were recorded on one machine;
// they must come out the same on every x86-64 machine and with every build preset (release, ci,
// debug, asan, and the portable x86-64-v2 build that .ci/run checks with scripts/golden-check),
// because flexdem compiles without FMA contraction (CMakeLists.txt) and takes its elementary
// functions from core/portable_math.hpp rather than from the CPU-dependent libm.
#include <gtest/gtest.h>

#include <filesystem>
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

}  // namespace

TEST(GoldenHashes, small_generation_and_short_bend_reproduce_the_recorded_hashes_on_one_thread) {
  expect_golden(1);
}

TEST(GoldenHashes, small_generation_and_short_bend_reproduce_the_recorded_hashes_on_two_threads) {
  expect_golden(2);
}
