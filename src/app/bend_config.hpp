#pragma once
// The config of `flexdem bend` (docs/bend-config.md is generated from its schema) and its
// reading into the bending run's spec (tests_virtual/bend_run.hpp).
#include "io/config.hpp"
#include "tests_virtual/bend_run.hpp"

namespace flexdem::app {

cfg::Schema bend_schema();

/// Reads and checks a validated config: the supports' geometry, the fit window and snapshots
/// inside the test, no bond failure with the static solver. Warns (stderr) of a 4-point a/L
/// below the standards' range. Throws InputError / cfg::ConfigError naming the file and key.
bending::RunSpec read_bend(const cfg::Config& c);

}  // namespace flexdem::app
