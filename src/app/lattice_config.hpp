#pragma once
// [lattice]: a regular packing for tests, demos and benchmarks (scene/lattice.hpp), declared once
// for the run config and the virtual tests' specimen keys.
#include <array>
#include <cstdint>

#include "io/config.hpp"
#include "scene/lattice.hpp"

namespace flexdem::app {

/// Declares [lattice] with the default count `n_default` of cells along x, y, z.
void add_lattice_keys(cfg::Schema& s, std::array<std::int64_t, 3> n_default);
/// Reads [lattice]; shell, density and seed are the caller's. Throws cfg::ConfigError for a count
/// below 1.
LatticeSpec read_lattice(const cfg::Config& c);

}  // namespace flexdem::app
