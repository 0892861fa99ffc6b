#pragma once
// A rank's share of a distributed static run (issue 13, "Distribution"; docs/static-solver.md,
// "More than one process"). With MPI each rank owns the block rows of a slab of the beam along x
// (Layout, layout.hpp). Its Slab is what it needs to evaluate those rows: the particles
// it owns, the ghosts their pairs reach, the bonds among them and the candidate contacts, as a
// State of their own. The explicit pipeline (reading or generating the specimen, the outputs)
// still sees the whole State on rank 0; a rank drops the whole State once it has its slab, so
// that no rank holds every particle while the solver runs, and rank 0 gathers the whole state
// back only for a snapshot and the outputs.
//
// Ghosts (for the slab's owned x range [lo, hi] when it is made): every particle that shares a
// bond with an owned one, and every particle with x in [lo - halo, hi + halo]. A contact
// candidate of an owned particle lies within 2 r_max + contact margin of it, so the halo
// 2 r_max + margin + slack holds every candidate while no particle has moved more than slack / 2
// along x since the slab was made (max_drift_m checks that over every rank).
//
// Ownership of what the ranks gather: a particle by the rank that owns its row, a bond and a
// contact candidate by the rank that owns its first end (i, the lower id): each once.
//
// The slab's particles, bonds and candidates keep the whole state's storage order, so its
// evaluation order follows that of the whole state (system.hpp).
#include <array>
#include <cstdint>
#include <vector>

#include "core/state.hpp"
#include "quasi_static/layout.hpp"

namespace flexdem::quasi_static {

struct Slab {
  State state;   // the owned particles and the ghosts (bodies, step and energies as the whole's)
  Layout layout; // over state's particles: their global rows, owned flags, this rank's rows
  std::vector<std::uint32_t> whole;  // [slab particles] storage index in the whole state
  // [laws][slab bonds of the table] index of the bond in the whole state's table
  std::array<std::vector<std::uint32_t>, BondSet::n_laws> bond_whole;
  std::size_t whole_particles = 0;                            // particles of the whole state
  std::array<std::size_t, BondSet::n_laws> whole_bonds{};     // bonds per table
  std::vector<double> x_made;  // [slab particles] x [m] when the slab was made
  double halo_m = 0;
};

/// This rank's slab of `whole` under `whole_layout` (slab_layout over the whole state), with
/// ghosts within halo_m along x of the owned range (and every bond partner).
Slab make_slab(const State& whole, const Layout& whole_layout, double halo_m);

/// The largest displacement along x [m] of any particle since its slab was made, over every
/// rank (each rank measures the particles it owns). Collective.
double max_drift_m(const Slab& slab);

/// What this rank owns of the slab's state, packed (every particle field, every bond column, the
/// candidates' histories), for unpack_owned.
std::vector<double> pack_owned(const Slab& slab);
/// Writes a packed share (of any rank) into `whole`, which has the whole state's particle and
/// bond counts (sized by begin_whole); the contact candidates are appended.
void unpack_owned(const std::vector<double>& buf, State& whole);
/// After the last unpack: the contact candidates in (id_i, id_j) order, as a Verlet list keeps
/// them (the shares come rank by rank).
void end_whole(State& whole);
/// A whole state sized for the unpacks: its particles and bond tables of the whole counts (their
/// values unset), no contacts, the bodies, step, time and energies of the slab's state.
State begin_whole(const Slab& slab);

/// A State with s's bodies, step, time, energies and radius mode, and no particles, bonds or
/// candidates: what `s` keeps on a rank while its slab is solved.
State without_particles(const State& s);

/// Collective: on rank 0 the whole state made from every rank's share (in rank order), on the
/// other ranks an empty State with the slab's bodies, step, time and energies.
State gather_whole(const Slab& slab);

}  // namespace flexdem::quasi_static
