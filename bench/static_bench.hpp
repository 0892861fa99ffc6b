#pragma once
// `flexdem bench static`: times the quasi-static 3-point bending solve (docs/static-solver.md)
// on bonded beams of growing size, and reports how its time and memory grow.
//
// Each size is the engine bench's beam (engine_bench.hpp) with the reference proportions scaled
// in all three directions together (length 4.27 mm, cross-section 235 um x 256 um at about 9,500
// spheres; about 4.7 times each at 10^6), span 0.843 of the length, load radius 100 um and
// dz_max 5 um times the same scale: the cm-scale samples of real tests are the large end.
#include <cstddef>
#include <string>
#include <vector>

namespace flexdem::bench {

struct StaticBenchOptions {
  std::vector<std::size_t> sizes = {10000};  // particles per beam, run in this order
  std::string linear_solver = "auto";        // test.linear_solver
  int increments = 10;                       // test.increments
  std::uint64_t seed = 1;
  std::string json_path;                     // optional: also write the JSON line here
};

/// Prints one line per size and, as the last line, one JSON object: {"runs": [{n_particles,
/// n_bonds, seconds, peak_rss_mib, E_Pa, ...}, ...], "processes", and the exponents of the
/// growth of time and memory with the particle count when two or more sizes ran}. Under
/// `mpirun` every rank runs, rank 0 prints. Returns 0 on success.
int run_static_bench(const StaticBenchOptions& opt);

}  // namespace flexdem::bench
