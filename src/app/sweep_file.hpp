#pragma once
// The sweep file of `flexdem sweep` (docs/sweep.md): a base bending config, overrides for every
// case, and [[param]] tables of swept keys with their values; the cases are the cartesian product.
#include <cstddef>
#include <string>
#include <vector>

namespace flexdem::app {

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

}  // namespace flexdem::app
