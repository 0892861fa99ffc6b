#pragma once
// `flexdem compress`: uniaxial compression (or tension) of a beam along x
// (tests_virtual/compression.hpp) on the same specimens as `flexdem bend` (a lattice, or a
// specimen file), with E from the slope of stress over extensometer strain (docs/compression.md).
#include <cstdint>
#include <string>
#include <vector>

#include "io/config.hpp"

namespace flexdem::app {

struct CompressOptions {
  std::string config_path;
  std::string out_dir;
  std::vector<std::string> overrides;
  bool force = false;
  std::string command_line;
};

/// What one run found; result.json holds the same values (and more).
struct CompressResult {
  double E_Pa = 0, E_std_err_Pa = 0, E_voigt_Pa = 0, fit_r2 = 0;
  double kinetic_to_elastic_max = 0, stress_end_Pa = 0, dt_s = 0;
  bool quasi_static = false;
  std::int64_t steps = 0;
};

cfg::Schema compress_schema();

/// Runs the test described by `c` into `dir` (prepared after the input checks; an existing
/// non-empty `dir` needs `force`). Throws InputError / cfg::ConfigError on bad input and
/// NumericalError on a blow-up.
CompressResult run_compress(const cfg::Config& c, const std::string& dir, bool force,
                            const std::string& command_line);

int compress_command(const CompressOptions& opt);

}  // namespace flexdem::app
