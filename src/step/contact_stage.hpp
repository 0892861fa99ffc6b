#pragma once
// The contact stage (spec §2): Hertz–Mindlin over the Verlet candidate pairs, per pair into
// per-pair-end slots (step/workspace.hpp, PairLoads) that the gather sums in partner-id order.
// Work is cut into fixed blocks (kPairBlock) independent of the thread count.
#include "core/model.hpp"
#include "core/state.hpp"
#include "step/workspace.hpp"

namespace flexdem {

/// Hertz–Mindlin contacts (spec §2) over the Verlet candidate pairs; writes w.contact_loads and
/// w.contact_dissipated. Returns the energy dissipated in the step [J] (deterministic sum).
double contact_forces(const Model& m, State& s, Workspace& w, double dt_hist);

}  // namespace flexdem
