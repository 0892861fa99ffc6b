// Replays the fuzzers' regression corpus (fuzz/corpus/<target>/, the seeds and every input the
// fuzzers found worth keeping) through the same target functions under the normal build: each
// input must be accepted or rejected with the reader's own error, never crash or throw anything
// else. scripts/fuzz runs the fuzzers themselves.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "fuzz/targets.hpp"

namespace {

namespace fs = std::filesystem;

template <class F>
void replay(const std::string& target, F f) {
  const fs::path dir = fs::path(FLEXDEM_SOURCE_DIR) / "fuzz" / "corpus" / target;
  ASSERT_TRUE(fs::is_directory(dir)) << dir;
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::ifstream in(e.path(), std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    EXPECT_NO_THROW(f(ss.str())) << e.path();
    ++n;
  }
  EXPECT_GT(n, 0) << "empty corpus " << dir;
}

TEST(FuzzCorpus, config_inputs_load_or_fail_with_a_config_error) {
  replay("config", flexdem::fuzz::config);
}

TEST(FuzzCorpus, state_file_inputs_read_or_fail_with_a_state_file_error) {
  replay("state_file", flexdem::fuzz::state_file);
}

TEST(FuzzCorpus, checkpoint_inputs_restore_or_fail_with_a_checkpoint_error) {
  replay("checkpoint", flexdem::fuzz::checkpoint);
}

}  // namespace
