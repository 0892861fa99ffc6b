// The configs shipped in examples/ load: each generator config (a [psd] table) against the
// generator's schema, each bending config (a [test] table outside examples/compression) against
// the bending test's, each compression config against the compression test's. A key renamed in
// a schema, or a value out of its range, then fails here rather than in a user's first run.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "app/bend_command.hpp"
#include "app/bend_config.hpp"
#include "app/compress_command.hpp"
#include "app/compress_config.hpp"
#include "app/generate_command.hpp"
#include "app/generate_config.hpp"
#include "io/config.hpp"

namespace flexdem {
namespace {

namespace fs = std::filesystem;

TEST(ExampleConfigs, every_generator_bending_and_compression_config_loads_against_its_schema) {
  const fs::path root = fs::path(FLEXDEM_SOURCE_DIR) / "examples";
  int loaded = 0;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (entry.path().extension() != ".toml") continue;
    std::ifstream in(entry.path());
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    auto has = [&](const char* table) {
      return text.rfind(table, 0) == 0 || text.find(std::string("\n") + table) != std::string::npos;
    };
    const std::string path = entry.path().string();
    SCOPED_TRACE(path);
    if (has("[psd]")) {
      EXPECT_NO_THROW(cfg::Config::from_file(path, app::generate_schema()));
      ++loaded;
    } else if (has("[test]") && path.find("/compression/") != std::string::npos) {
      EXPECT_NO_THROW(cfg::Config::from_file(path, app::compress_schema()));
      ++loaded;
    } else if (has("[test]")) {
      EXPECT_NO_THROW(cfg::Config::from_file(path, app::bend_schema()));
      ++loaded;
    }
  }
  EXPECT_GE(loaded, 10);
}

}  // namespace
}  // namespace flexdem
