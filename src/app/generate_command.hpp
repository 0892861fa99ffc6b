#pragma once
// `flexdem generate`: particle size distribution -> random placement -> compression -> bonding
// (spec §4). Writes the specimen file, VTK, summary.json and prints a summary.
#include <string>
#include <vector>

#include "io/config.hpp"

namespace flexdem::app {

struct GenerateOptions {
  std::string config_path;
  std::string config_text;  // when not empty: the config itself (config_path is then unused)
  std::string config_name;  // name used in messages for config_text
  std::string out_dir;
  std::vector<std::string> overrides;
  bool force = false;
  std::string command_line;
};

/// Schema of the generator config (docs/generator-config.md is generated from it).
cfg::Schema generate_schema();

int generate_command(const GenerateOptions& opt);

}  // namespace flexdem::app
