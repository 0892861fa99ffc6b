#pragma once
// The generator config of `flexdem generate` (docs/generator-config.md is generated from its
// schema) and its reading into the generation's spec (specimen/generation.hpp).
#include "io/config.hpp"
#include "specimen/generation.hpp"

namespace flexdem::app {

/// Schema of the generator config.
cfg::Schema generate_schema();

/// Reads a validated config: the PSD checked, the packing file resolved for specimen.source =
/// "csv". Throws InputError / cfg::ConfigError naming the file and key.
specimen::GenerationSpec read_generation(const cfg::Config& c);

}  // namespace flexdem::app
