#pragma once
// What `flexdem generate` writes at the end of a generation (docs/generator.md,
// docs/file-formats.md): the specimen file (specimen.state, or specimen.rejected.state when it
// misses the bounds, so that no later step takes it for a good one), its VTK files, the structure
// figures (structure.json) and summary.json.
#include <string>

#include "specimen/generation.hpp"

namespace flexdem::app {

struct GenerateOutputs {
  std::string state_name;  // the specimen file's name in the directory
  std::string summary;     // summary.json's text
};

GenerateOutputs write_generate_outputs(const specimen::Generation& g, const std::string& dir);

}  // namespace flexdem::app
