#pragma once
// Checks on the outputs of an interrupted or killed run (issue "Runs that survive"): every file
// is either absent or complete. Append-only CSVs may end in a partial line and are not checked;
// everything else is written atomically.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "io/checkpoint.hpp"
#include "io/state_file.hpp"
#include "support/cli.hpp"

namespace flexdem::testing {

inline void expect_outputs_complete_or_absent(const std::filesystem::path& dir) {
  if (!std::filesystem::exists(dir)) return;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string name = e.path().filename().string();
    if (name.find(".tmp.") != std::string::npos) continue;  // a temporary file, never renamed
    const std::string text = slurp(e.path());
    const auto ends_with = [&](const char* s) {
      const std::string x(s);
      return name.size() > x.size() && name.compare(name.size() - x.size(), x.size(), x) == 0;
    };
    if (name == "result.json" || name == "summary.json" || name == "structure.json") {
      EXPECT_TRUE(text.size() > 2 && text.substr(text.size() - 2) == "}\n") << name;
    } else if (ends_with(".vtp") || ends_with(".pvd")) {
      EXPECT_NE(text.find("</VTKFile>"), std::string::npos) << name << " is incomplete";
    } else if (name == "checkpoint.bin") {
      EXPECT_NO_THROW(io::CheckpointReader::parse(text, name)) << name;
    } else if (ends_with(".state")) {
      EXPECT_NO_THROW(io::read_state(e.path().string())) << name;
    } else if (name == "config.resolved.toml") {
      EXPECT_NE(text.find("[checkpoint]"), std::string::npos) << name << " is incomplete";
    }
  }
}

}  // namespace flexdem::testing
