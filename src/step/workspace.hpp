#pragma once
// Scratch buffers of the step (Box2D's "cold" side of the solver): derived from State every step or
// every neighbour rebuild, never needed to continue a run, so never checkpointed.
#include <cstdint>
#include <tuple>
#include <utility>
#include <vector>

#include "core/aligned.hpp"
#include "core/bond_laws.hpp"
#include "neighbor/partners.hpp"
#include "neighbor/verlet_list.hpp"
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

/// What the step derives from one bond table (law L); rebuilt when its bonds change.
template <class L>
struct BondTableWork {
  BondSegments segments;       // the table's per-segment load records (step/bond_segments.hpp)
  typename L::Cached cache;    // L::cache of the table
  // ---- failure (step/bond_breaks.hpp) ----
  bool failure = false;        // some intact bond of the table can break: the stage checks
  avec<std::uint8_t> pending;  // [n_bonds] BondFailure found by the last evaluation, valid only
                               // in blocks flagged in block_pending
  std::vector<std::uint8_t> block_pending;  // [n_bond_blocks of kPairBlock] some bond flagged
};

template <class Set>
struct BondWorkOf;
template <class... T>
struct BondWorkOf<BondSetOf<T...>> {
  using type = std::tuple<BondTableWork<typename T::Law>...>;
};
/// One BondTableWork per registered law, in the order of BondSet's tables.
using BondWork = BondWorkOf<BondSetBase>::type;

/// f(table, work) for each bond table of `set` with its work, in registration order.
template <class Set, class Work, class F>
void for_each_bond_table(Set& set, Work& work, F&& f) {
  [&]<std::size_t... I>(std::index_sequence<I...>) {
    (f(std::get<I>(set.tables), std::get<I>(work)), ...);
  }(std::make_index_sequence<std::tuple_size_v<std::remove_const_t<Work>>>{});
}

struct Workspace {
  Partners bond_partners;     // from the intact bonds of every table (Verlet exclusions)
  BondWork bonds;             // per table: segments, cache, failure flags
  Partners contact_partners;  // from the Verlet list; rebuilt with it
  OuterList outer_contacts;   // the wider list the Verlet list is rebuilt from
  PairLoads contact_loads;    // [n_pairs]
  avec<double> contact_dissipated;  // [n_pairs] energy dissipated this step [J]
  // With every particle pair elastic and frictionless (the generator's compaction) the contact
  // stage writes the force on j only, [n_pairs][3] [N]: the moments are zero. A third of the
  // memory traffic of contact_loads, in the stage and the gather.
  bool contact_forces_only = false;
  avec<double> contact_forces;
  std::int64_t contact_builds_seen = -1;
  bool bond_failure = false;  // some table checks failure
  std::vector<BondBreak> breaks;  // broken at the end of the last step: table by table in
                                  // registration order, bond order within a table
};

}  // namespace flexdem
