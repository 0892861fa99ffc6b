#pragma once
// `flexdem bend`: the virtual 3- and 4-point bending test (spec §5) on a specimen from
// `flexdem generate` or on a lattice beam.
#include <string>
#include <vector>

#include "io/config.hpp"

namespace flexdem::app {

struct BendOptions {
  std::string config_path;
  std::string out_dir;
  std::vector<std::string> overrides;
  bool force = false;
  std::string command_line;
};

cfg::Schema bend_schema();
int bend_command(const BendOptions& opt);

}  // namespace flexdem::app
