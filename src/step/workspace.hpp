#pragma once
// Scratch buffers of the step (Box2D's "cold" side of the solver): derived from State every step or
// every neighbour rebuild, never needed to continue a run, so never checkpointed.
#include <cstdint>
#include <vector>

#include "core/aligned.hpp"
#include "neighbor/partners.hpp"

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

/// Bond parameters shared by every bond (the usual case: a specimen bonded with one kn, kt, rb).
/// The bond loop then reads three arrays fewer per bond; it is memory-bound, so that is ~8 % of
/// its time (bench/README.md). Set by Engine when the bond list changes (refresh, Resume).
struct UniformBondParams {
  bool on = false;
  double kn = 0, kt = 0, rb = 0;  // [N/m^3], [N/m^3], [m]
};

/// Loads of the bonds, one slot per bond k: shape [n_bonds][6] = force on j (3) [N], moment on j
/// (3) [N m]. The force on i is -F_j and the moment on i follows from moment balance,
/// M_i = -M_j - d x F_j with d = x_j - x_i (the parallel bond's M_i = -(Mn n + Ms) - l_i n x Fs
/// and M_j = Mn n + Ms - l_j n x Fs add to -(l_i + l_j) n x Fs = -d x F_j, as l_i + l_j = |d| and
/// n x F_j = n x Fs). The gather computes it, so a bond writes and reads 6 numbers, not 9: the
/// bond stage and the gather are bound by this memory traffic (bench/README.md).
struct BondLoads {
  static constexpr std::size_t kStride = 6;
  avec<double> v;
  void resize(std::size_t n_bonds) { v.resize(n_bonds * kStride); }
};

struct Workspace {
  Partners bond_partners;     // from the bond list; rebuilt when bonds change
  Partners contact_partners;  // from the Verlet list; rebuilt with it
  BondLoads bond_loads;       // [n_bonds]
  PairLoads contact_loads;    // [n_pairs]
  avec<double> contact_dissipated;  // [n_pairs] energy dissipated this step [J]
  std::int64_t contact_builds_seen = -1;
  UniformBondParams uniform_bonds;  // from the bond list; rebuilt when bonds change
};

}  // namespace flexdem
