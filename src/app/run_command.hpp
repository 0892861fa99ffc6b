#pragma once
// `flexdem run`: build a scene from a config, run it, write the outputs.
#include <string>
#include <vector>

namespace flexdem::app {

struct RunOptions {
  std::string config_path;             // config file; empty with config_text set
  std::string config_text;             // the config itself (tests)
  std::string config_name = "config";  // name used in messages for config_text
  std::string out_dir;
  std::vector<std::string> overrides;  // --set key=value
  bool force = false;                  // allow writing into an existing non-empty directory
  std::string command_line;            // recorded in the resolved config
};

/// Returns the process exit code. Errors in the input are reported before anything is written.
int run_command(const RunOptions& opt);

}  // namespace flexdem::app
