#pragma once
// `flexdem bench engine`: times the explicit engine on a bonded beam of ~9,500 polydisperse
// spheres and ~63,000 bonds (the reference study's size), for 1 and 2 threads.
#include <cstdint>
#include <string>

#include "core/model.hpp"
#include "core/state.hpp"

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

/// A bonded beam with the reference study's cross-section (times cross_section_scale): BCC
/// sites in a 235 um x 256 um section, as long as `target` sites need, jittered, with log-normal
/// (in mass) diameters, d50,3 = 31 um, sigma_ln = 0.1, truncated at 2.5 sigma, shrunk where
/// needed so that no two physical spheres overlap. Bonds (kn = 1e15 N/m^3, kn/kt = 1.16,
/// r_b = 11 um) join every pair whose surface gap is at most 12 um. Small random velocities.
State make_bench_beam(const Model& m, std::uint64_t seed, std::size_t target,
                      double cross_section_scale = 1.0);

/// Prints figures and, as the last line, one JSON object with n_particles, n_bonds,
/// us_per_step_1_thread and us_per_step_2_threads (plus details). Returns 0 on success.
int run_engine_bench(const EngineBenchOptions& opt);

}  // namespace flexdem::bench
