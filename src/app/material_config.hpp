#pragma once
// [material]: the particle (and support) material of every config (run, generate, bend,
// compress), with the defaults of alpha-alumina (spec §1) and the ranges in one place.
#include <string>

#include "core/material.hpp"
#include "io/config.hpp"

namespace flexdem::app {

/// Declares [material] with `doc` as the table's description.
void add_material_keys(cfg::Schema& s, const std::string& doc);
/// Reads [material] from a validated config.
Material read_material(const cfg::Config& c);

}  // namespace flexdem::app
