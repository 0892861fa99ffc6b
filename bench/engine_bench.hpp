#pragma once
// `flexdem bench engine`: times the explicit engine on a bonded beam of ~9,500 polydisperse
// spheres and ~63,000 bonds (the reference study's size), for 1 and 2 threads.
#include <cstdint>
#include <string>

namespace flexdem::bench {

struct EngineBenchOptions {
  std::int64_t steps = 3000;   // timed steps per thread count
  std::int64_t warmup = 200;   // untimed steps first
  std::uint64_t seed = 1;
  std::size_t particles = 9500; // beam size (the cross-section stays the reference one)
  std::string specimen;        // optional: a state file to bond by the 12 um gap rule instead
  std::string json_path;       // optional: also write the JSON line here
  bool failure_check = false;  // give every bond a finite strength no load reaches (spec §8)
};

/// Prints figures and, as the last line, one JSON object with n_particles, n_bonds,
/// us_per_step_1_thread and us_per_step_2_threads (plus details). Returns 0 on success.
int run_engine_bench(const EngineBenchOptions& opt);

}  // namespace flexdem::bench
