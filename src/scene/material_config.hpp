#pragma once
// The [material] table shared by every config that builds particles (run, generate): one place
// for its keys, defaults (alpha-alumina, spec §1) and ranges.
#include <string>

#include "core/material.hpp"
#include "io/config.hpp"

namespace flexdem {

/// Declares [material] with `doc` as the table's description.
void add_material_keys(cfg::Schema& s, const std::string& doc);
/// Reads [material] from a validated config.
Material read_material(const cfg::Config& c);

}  // namespace flexdem
