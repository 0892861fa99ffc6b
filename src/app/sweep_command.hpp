#pragma once
// `flexdem sweep`: the cartesian product of listed values of bending-config keys, one
// `flexdem bend` run per case, sharing one specimen wherever the cases' specimen keys agree.
// The sweep file format is documented in docs/sweep.md.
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

/// One swept key and its values, as written in the sweep file.
struct SweepParam {
  std::string key;
  std::vector<std::string> values;  // override text per value ("1e+14", "5 mm/s", "auto")
};

/// A parsed sweep file.
struct SweepSpec {
  std::string base_path;            // the bending config every case starts from
  std::vector<std::string> set;     // overrides for every case
  std::vector<SweepParam> params;   // swept keys, the first varies slowest
};

/// Parses and checks a sweep file (throws InputError naming the file and key).
SweepSpec read_sweep(const std::string& path);

/// Index tuples of the cartesian product, the last parameter varying fastest.
std::vector<std::vector<std::size_t>> sweep_cases(const SweepSpec& spec);

int sweep_command(const SweepOptions& opt);

}  // namespace flexdem::app
