#pragma once
// The engine's State in a checkpoint archive: every array of particles, bonds, contacts (the
// Verlet list with its reference positions and tangential history) and bodies, the energy
// accumulators, the step and the time, all as their bits. Restored into a State and driven by an
// Engine built with Engine::Resume, the run continues exactly as if it had never stopped.
#include <string>

#include "core/state.hpp"
#include "io/checkpoint.hpp"

namespace flexdem::io {

void save_state(CheckpointWriter& w, const State& s);
/// Throws CheckpointError when a section is missing or the arrays disagree in size.
void load_state(const CheckpointReader& r, State& s);

/// A hash of every bit of the state (positions, velocities, forces, bond and contact history,
/// bodies, energy, step, time), for exactness tests and resume checks.
std::uint64_t state_bits_hash(const State& s);

}  // namespace flexdem::io
