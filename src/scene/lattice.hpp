#pragma once
// Regular packings for tests, demos and benchmarks: simple cubic, BCC or FCC sites, optionally
// jittered and polydisperse. Deterministic for a given seed.
#include <array>
#include <cstdint>
#include <string>

#include "core/particles.hpp"

namespace flexdem {

struct LatticeSpec {
  std::string type = "simple_cubic";     // simple_cubic | bcc | fcc
  std::array<std::int64_t, 3> n{6, 6, 30};  // cells along x, y, z
  double spacing_m = 32e-6;              // cubic cell edge [m] (simple cubic: centre distance)
  double radius_m = 15e-6;               // particle radius [m]
  double radius_spread = 0;              // relative standard deviation of radii (normal, +-3 sd)
  double jitter = 0;                     // uniform displacement, fraction of spacing, per axis
  Vec3 center{0, 0, 0};                  // centre of the site cloud [m]
  double shell_m = 0;                    // contact radius = radius + shell [m]
  double density_kg_m3 = 3980;
  std::uint64_t seed = 1;
};

/// Appends the lattice's particles with ids first_id, first_id+1, ... in x-major site order.
void add_lattice(const LatticeSpec& spec, Particles& p, std::int64_t first_id = 0);

}  // namespace flexdem
