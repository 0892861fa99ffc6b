#pragma once
// The bonded-particle system as the quasi-static solver sees it (spec §9): the net loads on every
// particle at a trial increment of the displacements and rotations, and the tangent stiffness
// blocks that the laws give for it.
//
// Unknowns: per particle, in storage order, q_a = (u_x, u_y, u_z, θ_x, θ_y, θ_z) [m, rad]
// measured from the last equilibrium (the committed State); the whole vector has shape [6 n].
// Kinematics are the explicit laws' own incremental update (laws/parallel_bond.hpp steps 1-4)
// taken as one step of length 1 with "velocities" q: the increment of a bond's loads is the law's
// increment for the relative motion q_j - q_i, so the static path is the explicit path in the
// limit of zero loading speed. Damping is off (beta = 0): it vanishes at zero speed.
//
// Three kinds of pairs load the particles:
//   - bonds of every registered law (core/bond_laws.hpp), from their committed history;
//   - Hertz–Mindlin contacts between unbonded particles (laws/hertz_mindlin.hpp), candidates
//     within `contact_margin` of touching, with their committed tangential history;
//   - Hertz contacts with the rigid supports (bodies/body_contacts.hpp), at the bodies' prescribed
//     positions.
// The tangent is the laws' material tangent (laws/pair_stiffness.hpp): df = -K dq. It leaves out
// the geometric stiffness of loads already carried (the turn of a bond's loads with its normal,
// the turn of a support's normal as a particle moves round it), terms of order F/d, about 1e-3 of
// the bond stiffness in a bending test; Newton then converges linearly at about that ratio
// instead of quadratically (quasi_static/newton.hpp). Contacts whose stiffness is zero at first
// touch (Hertz: k ~ sqrt(overlap)) get the stiffness at `min_overlap` while they are within
// `active_gap` of touching: an active set, so a contact that is about to close already resists.
// Only the Jacobian is changed by this; the loads, and so the equilibrium found, are exact.
#include <array>
#include <cstdint>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"

namespace flexdem::quasi_static {

/// 12 x 12 block of a pair, rows and columns (u_i, θ_i, u_j, θ_j); df = -K dq.
struct PairBlock {
  std::uint32_t i, j;  // storage indices
  double K[12][12];
};
/// 6 x 6 block of one particle (its contacts with the supports).
struct SelfBlock {
  std::uint32_t i;
  double K[6][6];
};

struct SystemOptions {
  double contact_margin_m = 0;  // candidate unbonded pairs: gap below this at the increment start
  double active_gap_m = 0;      // contacts this close to touching count as active in the tangent
  double min_overlap_m = 0;     // active contacts' stiffness is taken at no less than this overlap
};

/// What one evaluation at a trial increment gives.
struct Evaluation {
  std::vector<double> load;          // [6 n] net force [N] and moment [N m] on each particle
  std::vector<PairBlock> pairs;      // bonds, then candidate contacts (fixed order and count)
  std::vector<SelfBlock> selves;     // particles touching (or near) a support, in storage order
  std::vector<Vec3> body_force;      // [n_bodies] force of the particles on each body [N]
  std::vector<Vec3> body_torque;     // [n_bodies] its torque about the body's position [N m]
  std::size_t active_contacts = 0;   // unbonded contacts in the active set
  std::size_t support_contacts = 0;  // particle-support contacts with overlap > 0
};

/// The system of one increment: the committed state it starts from, its candidate contacts and
/// the supports' positions for the increment (set in the State's bodies before constructing).
class System {
 public:
  System(const Model& m, const State& committed, const SystemOptions& opt);

  /// Loads (always) and tangent blocks (when `tangent`) at the trial increment q [6 n]. Only the
  /// particles with owned[a] != 0 get loads, and only pairs touching one are evaluated (a
  /// distributed run's slab; empty: all).
  void evaluate(const std::vector<double>& q, bool tangent, Evaluation& out,
                const std::vector<std::uint8_t>& owned = {}) const;

  /// Takes the increment q: positions, orientations and every history advance to it in `s`
  /// (the committed state this System was built from), and the supports' reactions are stored.
  void commit(const std::vector<double>& q, State& s) const;

  std::size_t particles() const { return n_; }
  std::size_t candidate_contacts() const { return contacts_.size(); }

 private:
  const Model& m_;
  const State& s0_;
  SystemOptions opt_;
  std::size_t n_;
  Contacts contacts_;  // candidate unbonded pairs with the committed tangential history

  // The work shared by evaluate and commit; writes the advanced histories into `bonds`,
  // `contacts` when given.
  void run(const std::vector<double>& q, bool tangent, Evaluation& out,
           const std::vector<std::uint8_t>& owned, BondSet* bonds, Contacts* contacts) const;
};

}  // namespace flexdem::quasi_static
