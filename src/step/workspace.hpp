#pragma once
// Scratch buffers of the step (Box2D's "cold" side of the solver): derived from State every step or
// every neighbour rebuild, never needed to continue a run, so never checkpointed.
#include <cstdint>
#include <vector>

#include "core/aligned.hpp"
#include "neighbor/partners.hpp"

namespace flexdem {

/// Loads of one kind of pair, one slot per pair end: slot 2k+0 is the load on particle i of pair
/// k, slot 2k+1 the load on j. Shape [2 n_pairs][6]: fx, fy, fz [N], mx, my, mz [N m]. The six
/// numbers of a slot are adjacent because the gather reads them together (one cache line instead
/// of six).
struct PairLoads {
  static constexpr std::size_t kStride = 6;
  avec<double> v;
  void resize(std::size_t n_pairs) { v.resize(2 * n_pairs * kStride); }
  double* slot(std::size_t e) { return v.data() + e * kStride; }
  const double* slot(std::size_t e) const { return v.data() + e * kStride; }
};

struct Workspace {
  Partners bond_partners;     // from the bond list; rebuilt when bonds change
  Partners contact_partners;  // from the Verlet list; rebuilt with it
  PairLoads bond_loads;       // [2 n_bonds]
  PairLoads contact_loads;    // [2 n_pairs]
  avec<double> contact_dissipated;  // [n_pairs] energy dissipated this step [J]
  std::int64_t contact_builds_seen = -1;
};

}  // namespace flexdem
