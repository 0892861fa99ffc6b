#pragma once
// Scratch buffers of the step (Box2D's "cold" side of the solver): derived from State every step or
// every neighbour rebuild, never needed to continue a run, so never checkpointed.
#include <cstdint>
#include <vector>

#include "core/aligned.hpp"
#include "laws/parallel_bond.hpp"
#include "neighbor/partners.hpp"
#include "step/bond_breaks.hpp"
#include "step/bond_segments.hpp"

namespace flexdem {

/// Loads of one kind of pair, one slot per pair k: shape [n_pairs][9] = moment on i (3) [N m],
/// force on j (3) [N], moment on j (3) [N m]; the force on i is minus the force on j. With this
/// order each end's six numbers are adjacent: i reads slot[0..5] = (M_i, F_j), j reads
/// slot[3..8] = (F_j, M_j), so the gather adds one contiguous run per entry.
struct PairLoads {
  static constexpr std::size_t kStride = 9;
  avec<double> v;
  void resize(std::size_t n_pairs) { v.resize(n_pairs * kStride); }
  double* slot(std::size_t k) { return v.data() + k * kStride; }
  const double* slot(std::size_t k) const { return v.data() + k * kStride; }
};

struct Workspace {
  Partners bond_partners;     // from the bond list; rebuilt when bonds change (Verlet exclusions)
  BondSegments bond_segments; // from the bond list; rebuilt when bonds change; holds the bond sums
  Partners contact_partners;  // from the Verlet list; rebuilt with it
  PairLoads contact_loads;    // [n_pairs]
  avec<double> contact_dissipated;  // [n_pairs] energy dissipated this step [J]
  std::int64_t contact_builds_seen = -1;
  laws::ParallelBond::Cached bond_cache;  // from the bond list; rebuilt when bonds change
  // ---- failure (step/bond_breaks.hpp) ----
  bool bond_failure = false;  // some intact bond has a finite strength: the bond stage checks
  avec<std::uint8_t> bond_pending;         // [n_bonds] Failure mode found by the last evaluation,
                                           // valid only in blocks flagged in block_pending
  std::vector<std::uint8_t> block_pending; // [n_bond_blocks of kPairBlock] some bond flagged
  std::vector<BondBreak> breaks;           // broken at the end of the last step, bond order
};

}  // namespace flexdem
