#pragma once
// `flexdem generate`: particle size distribution -> random placement -> compression -> bonding
// (spec §4). Writes the specimen file, VTK, summary.json and prints a summary.
#include <string>
#include <vector>

#include "io/checkpoint.hpp"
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

/// Loads the config and runs the generator (installs the SIGINT / SIGTERM handlers). Returns 0, or
/// 4 when the specimen misses the bounds (it is then written as specimen.rejected.state).
int generate_command(const GenerateOptions& opt);

/// The generator on a loaded config, writing into `dir`. With `resume` (a checkpoint of a
/// generate run in `dir`, written with this config) it continues from the checkpoint bit for bit;
/// the directory is then not prepared again. Checkpoints follow the [checkpoint] keys; a stop
/// (signal or checkpoint.stop_*) writes one and throws app::Interrupted.
int run_generate(const cfg::Config& c, const std::string& dir, bool force,
                 const std::string& command_line, const io::CheckpointReader* resume = nullptr);

}  // namespace flexdem::app
