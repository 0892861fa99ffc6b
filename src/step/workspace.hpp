#pragma once
// Scratch buffers of the step (Box2D's "cold" side of the solver): derived from State every step or
// every neighbour rebuild, never needed to continue a run, so never checkpointed.
#include <cstdint>
#include <vector>

#include "core/aligned.hpp"
#include "neighbor/partners.hpp"

namespace flexdem {

/// Loads of one kind of pair, one slot per pair k: shape [n_pairs][9] = force on j (fx, fy, fz)
/// [N], moment on i (3) and moment on j (3) [N m]. The force on i is the negative of the force on
/// j. A slot's numbers are adjacent because the gather reads them together.
struct PairLoads {
  static constexpr std::size_t kStride = 9;
  avec<double> v;
  void resize(std::size_t n_pairs) { v.resize(n_pairs * kStride); }
  double* slot(std::size_t k) { return v.data() + k * kStride; }
  const double* slot(std::size_t k) const { return v.data() + k * kStride; }
};

struct Workspace {
  Partners bond_partners;     // from the bond list; rebuilt when bonds change
  Partners contact_partners;  // from the Verlet list; rebuilt with it
  PairLoads bond_loads;       // [n_bonds]
  PairLoads contact_loads;    // [n_pairs]
  avec<double> contact_dissipated;  // [n_pairs] energy dissipated this step [J]
  std::int64_t contact_builds_seen = -1;
};

}  // namespace flexdem
