#pragma once
// Fixture for the tests of the plot scripts in scripts/: a fresh temporary directory per test
// (kept when the test fails, for a look at the inputs), and a runner that captures the script's
// stderr.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <string>
#include <utility>

namespace flexdem::testing {

class ScriptTest : public ::testing::Test {
 protected:
  explicit ScriptTest(std::string script) : script_(std::move(script)) {}
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           (std::string("flexdem_") + info->test_suite_name() + "_" + info->name() + "_" +
            std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) std::filesystem::remove_all(dir_);
  }
  /// Runs `/usr/bin/python3 scripts/<script> dir_` (stdout and stderr to files in dir_) and
  /// returns its exit status, -1 if it did not run.
  int run_script() {
    const std::string cmd = "/usr/bin/python3 " FLEXDEM_SOURCE_DIR "/scripts/" + script_ + " '" +
                            dir_.string() + "' >'" + (dir_ / "out.txt").string() + "' 2>'" +
                            (dir_ / "err.txt").string() + "'";
    const int status = std::system(cmd.c_str());
    if (status == -1 || !WIFEXITED(status)) return -1;
    return WEXITSTATUS(status);
  }
  /// Each file exists in dir_ and is more than a header (a PNG with something drawn).
  void expect_figures(std::initializer_list<const char*> names) const {
    for (const char* f : names) {
      const std::filesystem::path png = dir_ / f;
      ASSERT_TRUE(std::filesystem::exists(png)) << png;
      EXPECT_GT(std::filesystem::file_size(png), 1000u) << png;
    }
  }
  /// The script exits with status 1 and says `message` on stderr.
  void expect_failure(const std::string& message) {
    EXPECT_EQ(run_script(), 1) << script_;
    EXPECT_NE(err().find(message), std::string::npos) << err();
  }
  std::string err() const {
    std::ifstream in(dir_ / "err.txt");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  std::string script_;
  std::filesystem::path dir_;
};

}  // namespace flexdem::testing
