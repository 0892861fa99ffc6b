#pragma once
// `flexdem demo`: the README's main job. Generates a small random bonded beam (about 2,900
// alumina spheres, the reference PSD) and runs the 3-point bending test on it, in about 30 s on
// 2 cores; prints E and where the outputs and plots are.
#include <string>
#include <vector>

namespace flexdem::app {

struct DemoOptions {
  std::string out_dir = "flexdem-demo";
  std::vector<std::string> overrides;  // for the bending config
  bool force = false;
  std::string command_line;
};

/// The demo's generator and bending configs (TOML).
std::string demo_generator_toml();
std::string demo_bend_toml();

int demo_command(const DemoOptions& opt);

}  // namespace flexdem::app
