#pragma once
// `flexdem sweep`: the cartesian product of listed values of bending-config keys, one
// `flexdem bend` run per case, sharing one specimen wherever the cases' specimen keys agree.
// The sweep file (app/sweep_file.hpp) is documented in docs/sweep.md.
#include <string>
#include <vector>

namespace flexdem::app {

struct SweepOptions {
  std::string config_path;
  std::string out_dir;
  std::vector<std::string> overrides;  // applied to every case, after the sweep file's `set`
  bool force = false;
  bool dry_run = false;                // list the cases and check every config, run nothing
  bool resume = false;                 // continue in out_dir: finished cases are kept, an
                                       // interrupted one resumes from its checkpoint
  std::string command_line;
};

int sweep_command(const SweepOptions& opt);

}  // namespace flexdem::app
