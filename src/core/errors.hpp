#pragma once
#include <stdexcept>
#include <string>

namespace flexdem {

/// A numerical fault inside a step (NaN/Inf, a runaway particle). The message names the particle
/// id, the step, the quantity and the likely cause.
struct NumericalError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Invalid input detected at a boundary (config, files, command line).
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace flexdem
