#pragma once
// Tables shared by several configs (run, generate, bend): one place for their keys, defaults
// (alpha-alumina, spec §1) and ranges.
#include <string>

#include <cstdint>

#include "core/material.hpp"
#include "io/config.hpp"
#include "scene/lattice.hpp"

namespace flexdem {

/// Declares [material] with `doc` as the table's description.
void add_material_keys(cfg::Schema& s, const std::string& doc);
/// Reads [material] from a validated config.
Material read_material(const cfg::Config& c);

/// The file named by the string key `key`, relative paths taken relative to the config file's
/// folder. An empty value is an error naming the key and `when` (the setting that requires it).
std::string required_path(const cfg::Config& c, std::string_view key, std::string_view when);

/// Declares [lattice] (a regular packing for tests, demos and benchmarks) with the default count
/// `n_default` of cells along x, y, z.
void add_lattice_keys(cfg::Schema& s, std::array<std::int64_t, 3> n_default);
/// Reads [lattice]; shell, density and seed are the caller's.
LatticeSpec read_lattice(const cfg::Config& c);

}  // namespace flexdem
