#pragma once
// `flexdem compress`: uniaxial compression (or tension) of a beam along x
// (tests_virtual/compression.hpp) on the same specimens as `flexdem bend` (a lattice, or a
// specimen file), with E from the slope of stress over extensometer strain (docs/compression.md).
#include <string>
#include <vector>

#include "io/config.hpp"
#include "tests_virtual/compress_run.hpp"

namespace flexdem::app {

struct CompressOptions {
  std::string config_path;
  std::string out_dir;
  std::vector<std::string> overrides;
  bool force = false;
  std::string command_line;
};

/// What one run found (tests_virtual/compress_run.hpp); result.json holds the same values (and
/// more).
using CompressResult = compression::Result;

/// Runs the test described by `c` into `dir` (prepared after the input checks; an existing
/// non-empty `dir` needs `force`). Throws InputError / cfg::ConfigError on bad input and
/// NumericalError on a blow-up.
CompressResult run_compress(const cfg::Config& c, const std::string& dir, bool force,
                            const std::string& command_line);

int compress_command(const CompressOptions& opt);

}  // namespace flexdem::app
