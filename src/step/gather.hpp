#pragma once
#include "core/model.hpp"
#include "core/state.hpp"
#include "step/workspace.hpp"

namespace flexdem {

/// Sets each particle's force and torque from its bond and contact loads. Each sum runs in a fixed
/// order: bonds as the particle's segment records in segment order (step/bond_segments.hpp);
/// contacts per side, the partners with larger id (in id order) and those with smaller id (in id
/// order) summed separately; then combined in a fixed expression. Bit-identical for any thread
/// count and any rebuild history.
void gather_pair_loads(Particles& p, const Workspace& w);

struct DampingEnergy {
  double dissipated = 0;       // viscous and local damping, this step [J]
  double constraint_work = 0;  // work done on prescribed particles by their constraint [J]
};
/// Local damping F_k -= alpha |F_k| sign(v_k) (Model::local_damping, on the force of the bonds and
/// contacts), then mass-proportional viscous damping F -= gamma m v, T -= gamma I w (each off at
/// 0), and the work of the constraint that holds prescribed particles at their velocity.
DampingEnergy apply_damping_and_constraints(const Model& m, State& s);

}  // namespace flexdem
