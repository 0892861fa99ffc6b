#pragma once
// Wall time for the diagnostics and the result records (never for results: nothing computed
// depends on it).
#include <chrono>

namespace flexdem {

/// Seconds since t0 on the steady clock.
inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace flexdem
