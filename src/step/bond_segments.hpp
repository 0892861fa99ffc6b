#pragma once
// Bond loads summed per segment of the bond list (the bond stage's half of "gather").
//
// Each bond adds its loads straight into small per-segment accumulators instead of writing a slot
// that a later pass gathers: the bond list (sorted by particle-id pair) is cut into segments of a
// fixed number of bonds, and each segment has one accumulator record per particle it touches.
// Within a segment the bonds add in bond order; a particle's total is then the sum of its records
// in segment order. Both orders follow from the bond list alone, never from the thread count or
// the neighbour list, so results are bit-identical for any thread count and across restarts
// (ARCHITECTURE.md, "Determinism"). A segment's records are a few kB and stay in L1 while its bonds
// run, so the bond loads never travel through memory: the slot-and-gather scheme wrote 48 B and
// read 96 B per bond and step, and its two loops per particle over partner lists of varying
// length ran a third slower on a random packing than on a regular lattice (bench/README.md).
#include <cstdint>
#include <vector>

#include "core/aligned.hpp"

namespace flexdem {

struct BondSegments {
  /// Bonds per segment: a multiple of the pair block (kPairBlock), so blocks never straddle two
  /// segments; small enough that a segment's records fit L1, large enough that few particles
  /// are split between segments. Fixed, because it defines the order of the sums.
  static constexpr std::size_t kBonds = 1024;
  /// Record: force (3) [N], moment (3) [N m], 2 unused, so a record is one 64-byte cache line.
  static constexpr std::size_t kStride = 8;

  std::vector<std::uint32_t> first_record;  // [n_segments + 1]: records of segment g
  avec<std::uint16_t> li, lj;                // [n_bonds]: record of i and of j, local to the segment
  avec<double> acc;                          // [n_records][kStride], filled by the bond stage
  std::vector<std::uint32_t> offset;         // [n_particles + 1] into `record`
  std::vector<std::uint32_t> record;         // [n_records]: records of particle a, segment order

  std::size_t segments() const { return first_record.empty() ? 0 : first_record.size() - 1; }
};

/// Builds the segments of the bond list (i[k], j[k]: storage indices) over n particles.
BondSegments build_bond_segments(std::size_t n_particles, const avec<std::uint32_t>& i,
                                 const avec<std::uint32_t>& j);

}  // namespace flexdem
