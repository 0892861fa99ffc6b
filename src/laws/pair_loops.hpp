#pragma once
// Generic loops that drive the pair laws over struct-of-arrays data (HOOMD-blue's evaluator
// pattern): the law is a small struct, the loop gathers its inputs and scatters its loads into
// per-pair-end slots (contacts) or per-segment sums (bonds, step/bond_segments.hpp). Work is cut
// into fixed blocks (kPairBlock) independent of the thread count.
#include "core/model.hpp"
#include "core/state.hpp"
#include "step/workspace.hpp"

namespace flexdem {

inline constexpr std::size_t kPairBlock = 256;

/// Parallel bonds (spec §3): updates every bond's history by one step of length dt_hist (0 to
/// evaluate loads without advancing history) and adds the loads into w.bond_segments' records.
void bond_forces(const Model& m, State& s, Workspace& w, double dt_hist);

/// The bond parameters if every bond has the same kn, kt and rb (`on`), else `on = false`.
UniformBondParams uniform_bond_params(const Bonds& b);

/// Hertz–Mindlin contacts (spec §2) over the Verlet candidate pairs; writes w.contact_loads and
/// w.contact_dissipated. Returns the energy dissipated in the step [J] (deterministic sum).
double contact_forces(const Model& m, State& s, Workspace& w, double dt_hist);

}  // namespace flexdem
