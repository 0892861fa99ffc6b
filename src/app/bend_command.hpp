#pragma once
// `flexdem bend`: the virtual 3- and 4-point bending test (spec §5) on a specimen from
// `flexdem generate` (read from a file, or generated from a generator config first) or on a
// lattice beam.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "io/checkpoint.hpp"
#include "io/config.hpp"
#include "quasi_static/elastic_path.hpp"
#include "tests_virtual/bend_run.hpp"

namespace flexdem::app {

struct BendOptions {
  std::string config_path;
  std::string config_text;  // when not empty: the config itself (config_path is then unused)
  std::string config_name;  // name used in messages for config_text
  std::string out_dir;
  std::vector<std::string> overrides;
  bool force = false;
  std::string command_line;
};

/// What one bending run found (tests_virtual/bend_run.hpp); result.json holds the same values
/// (and more).
using BendResult = bending::Result;

/// Loads the bending config of `opt` (file or text, plus overrides). Throws cfg::ConfigError.
cfg::Config load_bend_config(const BendOptions& opt);

/// Runs the test described by `c` into the directory `dir`, which it prepares after the input
/// checks (prepare_output_dir: an existing non-empty `dir` needs `force`). Throws InputError / cfg::ConfigError on bad input, NumericalError on a
/// blow-up.
/// With `resume_specimen` (and no `resume`) the bending run starts afresh in `dir` on the
/// specimen that dir/specimen holds, or continues that specimen's interrupted generation first.
/// With `resume` (a checkpoint of this run, read from dir/checkpoint.bin) the run continues
/// from it bit for bit and appends to the outputs in `dir`. A run that is interrupted (SIGINT,
/// SIGTERM, checkpoint.stop_*) writes a checkpoint and throws app::Interrupted.
/// `elastic_path` (a static run with bond failure): the equilibria before the first break, shared
/// with runs of other strength draws on the same specimen and model (quasi_static/elastic_path.hpp).
BendResult run_bend(const cfg::Config& c, const std::string& dir, bool force,
                    const std::string& command_line,
                    const io::CheckpointReader* resume = nullptr, bool resume_specimen = false,
                    std::shared_ptr<quasi_static::ElasticPath> elastic_path = nullptr);

int bend_command(const BendOptions& opt);

/// The values of a result.json written by run_bend (a finished case of a resumed sweep).
BendResult read_bend_result(const std::string& path);

}  // namespace flexdem::app
