#pragma once
// The config of `flexdem compress` (docs/compress-config.md is generated from its schema) and its
// reading into the compression run's spec (tests_virtual/compress_run.hpp).
#include "io/config.hpp"
#include "tests_virtual/compress_run.hpp"

namespace flexdem::app {

cfg::Schema compress_schema();

/// Reads and checks a validated config: a lattice or a specimen file (not "generate"), no bond
/// strengths, a fit window inside the test. Throws InputError / cfg::ConfigError naming the file
/// and key.
compression::RunSpec read_compress(const cfg::Config& c);

}  // namespace flexdem::app
