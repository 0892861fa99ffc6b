#pragma once
// Energy bookkeeping (deterministic sums). Kinetic: 1/2 m v^2 and 1/2 I w^2. Bond elastic: the
// spring energy of each parallel bond (laws/parallel_bond.hpp) plus 2/5 F d of the bonded-pair
// Hertz force. Contact elastic: 8/15 E* sqrt(R*) d^(5/2) + 1/2 S_t |d_t|^2 per contact.
#include <cstdint>
#include <string>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"

namespace flexdem {

/// Fills the on-demand terms of s.energy (kinetic, bond and contact elastic); the integrated terms
/// (dissipated, body work) are kept by the step.
void update_energy(const Model& m, State& s);
/// The same over a distributed run's slab (quasi_static/slab.hpp): only the particles with
/// owned[a] != 0 and the pairs whose first end is owned count, so that the ranks' terms add up
/// to the whole state's (the caller adds them).
void update_energy(const Model& m, State& s, const std::vector<std::uint8_t>& owned);

/// FNV-1a hash over the bits of positions, velocities, angular velocities, orientations, bond
/// history and contact history, in id order: equal hashes mean bit-identical states.
std::uint64_t state_hash(const State& s);
std::string hash_hex(std::uint64_t h);

}  // namespace flexdem
