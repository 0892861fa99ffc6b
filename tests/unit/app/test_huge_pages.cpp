// flexdem restarts itself once at launch with glibc's huge-page advice (app/huge_pages.hpp) where
// the kernel's THP mode is "madvise"; FLEXDEM_HUGE_PAGES=0 keeps it from doing so. It changes
// the memory layout only: a static bend records which way it ran, and gives the same bits.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include "support/cli.hpp"
#include "support/temp_dir.hpp"
#include "tests_virtual/bend_run.hpp"

namespace {

namespace fs = std::filesystem;

[[maybe_unused]] std::string thp_mode() {  // (unused under AddressSanitizer)
  std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  if (!std::getline(in, line)) return "";
  const auto a = line.find('['), b = line.find(']');
  return a == std::string::npos || b == std::string::npos ? "" : line.substr(a + 1, b - a - 1);
}

// Sets an environment variable for a scope (nullptr: unset), and restores it.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) setenv(name, value, 1);
    else unsetenv(name);
  }
  ~ScopedEnv() {
    if (old_) setenv(name_.c_str(), old_->c_str(), 1);
    else unsetenv(name_.c_str());
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  std::string name_;
  std::optional<std::string> old_;
};

TEST(HugePages, a_bend_restarts_with_huge_pages_where_the_kernel_takes_advice_and_keeps_its_bits) {
  const fs::path dir = flexdem::test::temp_dir("flexdem-huge-pages");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path cfg = dir / "case.toml";
  std::ofstream(cfg) << "[specimen]\nsource = \"lattice\"\n[lattice]\nn = [40, 5, 5]\n"
                        "[test]\nspan = \"1.1 mm\"\ndz_max = \"0.5 um\"\nsolver = \"static\"\n"
                        "increments = 4\n[output]\nplots = false\n";
  const ScopedEnv no_tunables("GLIBC_TUNABLES", nullptr);
  const flexdem::testing::CliResult with =
      flexdem::testing::run_flexdem("bend " + cfg.string() + " -o " + (dir / "with").string());
  ASSERT_EQ(with.status, 0) << with.output;
  flexdem::testing::CliResult without{};
  {
    const ScopedEnv off("FLEXDEM_HUGE_PAGES", "0");
    without = flexdem::testing::run_flexdem("bend " + cfg.string() + " -o " + (dir / "without").string());
  }
  ASSERT_EQ(without.status, 0) << without.output;
  const std::string jw = flexdem::testing::slurp(dir / "with" / "result.json");
  const std::string jo = flexdem::testing::slurp(dir / "without" / "result.json");
#if defined(__SANITIZE_ADDRESS__)
  const bool expect = false;  // AddressSanitizer's allocator takes no glibc tunable
#else
  const bool expect = thp_mode() == "madvise";
#endif
  EXPECT_NE(jw.find(expect ? "\"huge_pages\": true" : "\"huge_pages\": false"), std::string::npos)
      << "THP mode '" << thp_mode() << "'\n" << jw;
  EXPECT_NE(jo.find("\"huge_pages\": false"), std::string::npos) << jo;
  const flexdem::bending::Result rw = flexdem::bending::read_result((dir / "with" / "result.json").string());
  const flexdem::bending::Result ro = flexdem::bending::read_result((dir / "without" / "result.json").string());
  EXPECT_EQ(rw.E_Pa, ro.E_Pa) << "the memory layout changed the modulus";
  fs::remove_all(dir);
}

}  // namespace
