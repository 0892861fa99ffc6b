#pragma once
// The specimen a virtual test generates for itself (specimen.source = "generate"): the generator
// config specimen.generator, with specimen.generator_set, the test's seed and its checkpoint
// policy, run as `flexdem generate` would into a folder of the test's output directory.
#include <string>

#include "io/config.hpp"

namespace flexdem::app {

/// Generates the specimen of a config with specimen.source = "generate" into `dir` (as
/// `flexdem generate` would) and returns the path of its specimen file. Throws InputError when the
/// specimen misses the generator's bounds. With `resume`, a finished specimen in `dir` is used
/// as it is and an interrupted generation there continues from its checkpoint.
std::string generate_specimen_for(const cfg::Config& c, const std::string& dir,
                                  const std::string& command_line, bool resume = false);

}  // namespace flexdem::app
