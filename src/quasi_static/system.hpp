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
// instead of quadratically (quasi_static/newton.hpp). Contacts are in the tangent while they
// touch at the trial increment, with the law's stiffness at the trial overlap: the active set is
// updated at every Newton iteration. A Hertz contact's stiffness is zero at first touch
// (k ~ sqrt(overlap)): a step onto a support that is not yet touching is held by nothing but the
// bonds and the ground stiffness, and would overshoot by millimetres; newton.cpp shortens such a
// step so that no support overlap grows by more than the increment (support_approach). (Giving
// the open contacts near touching the stiffness of a small overlap, as an earlier version did,
// made the Jacobian disagree with the loads wherever such a contact stayed open, and Newton
// converged linearly at a ratio of about 0.3 per iteration on the reference specimen.) Only the
// Jacobian is changed; the loads are exact.
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"
#include "laws/pair_stiffness.hpp"
#include "quasi_static/row_blocks.hpp"

namespace flexdem::quasi_static {

/// The tangent of a pair in compact form (80 bytes): its 12 x 12 block, rows and columns
/// (u_i, θ_i, u_j, θ_j) with df = -K dq, is laws::pair_tangent(point), expanded only where it
/// is added into a matrix (the expanded blocks took 7.6 KiB per particle an evaluation).
struct PairTangent {
  std::uint32_t i, j;      // storage indices
  laws::PairPoint point;   // normal, arms and springs; zero springs: an open contact
  // Left unset by default, so that a vector of 10^6..10^7 of them is sized without a pass that
  // zeroes it (System::run's blocks fill their entries).
  PairTangent() {}  // NOLINT(modernize-use-equals-default): = default would zero them in resize
  PairTangent(std::uint32_t i_, std::uint32_t j_, const laws::PairPoint& p) : i(i_), j(j_), point(p) {}
  void block(double (&K)[12][12]) const { laws::pair_tangent(point, K); }
  /// The 6 x 6 part K[6 side .., 6 other ..] (0: i, 1: j).
  void part(int side, int other, double (&K)[6][6]) const {
    laws::pair_tangent_part(point, side, other, K);
  }
};
/// 6 x 6 block of one particle (its contacts with the supports).
struct SelfBlock {
  std::uint32_t i;
  double K[6][6];
};

/// One particle–support contact of the tangent: the stiffness k n n^T on the particle's
/// translations (a frictionless Hertz contact: rank one, along the normal).
struct SupportSpring {
  std::uint32_t i;     // particle (storage index)
  std::uint32_t body;  // support
  double k;            // normal stiffness [N/m]
  double n[3];         // unit normal
};

struct SystemOptions {
  double contact_margin_m = 0;  // candidate unbonded pairs: gap below this at the increment start
  // [n particles of the committed state] 1 for debris: a particle that no intact bond holds
  // while the beam is bonded (StaticRun keeps them over every rank: a ghost's verdict is its
  // owner's). Its contacts are frictionless: held by friction alone, a loose grain's equilibrium
  // is not unique (any slip inside the cones balances it), and a Newton solve alternating
  // between stick and slip on it stalls (docs/static-solver.md, "Debris"). Empty: none.
  std::vector<std::uint8_t> debris;
};

/// [n particles of s] 1 for each particle some intact bond holds (of any law), else 0: the
/// complement of debris (newton.cpp's loose particles, SystemOptions::debris).
std::vector<std::uint8_t> held_by_bonds(const State& s);

/// What one evaluation at a trial increment gives.
struct Evaluation {
  std::vector<double> load;          // [6 n] net force [N] and moment [N m] on each particle
  std::vector<PairTangent> pairs;    // bonds, then candidate contacts (fixed order and count)
  std::vector<SelfBlock> selves;     // particles touching a support, in storage order
  std::vector<SupportSpring> springs;  // every support contact (also without the tangent)
  std::vector<Vec3> body_force;      // [n_bodies] force of the particles on each body [N]
  std::vector<Vec3> body_torque;     // [n_bodies] its torque about the body's position [N m]
  std::size_t active_contacts = 0;   // unbonded contacts touching (in the tangent)
  std::size_t support_contacts = 0;  // particle-support contacts with overlap > 0
};

/// The mean stiffness of the pairs that hold (a zero-stiffness open contact left out), over every
/// rank: a translational spring [N/m] and a rotational one [N m/rad] per pair, each a third of
/// the trace of its part of the pair's block (laws/pair_stiffness.hpp). What the ground stiffness
/// (newton.cpp) and a protocol's force scale are measured against. Collective with MPI (a pair
/// with an end on each of two ranks counts on both).
struct MeanPairStiffness {
  double translational = 0, rotational = 0;  // 0 without pairs
  double pairs = 0;                           // the pairs counted
};
MeanPairStiffness mean_pair_stiffness(const std::vector<PairTangent>& pairs);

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

  /// How far the step dq [6 n] from q pushes the particles into the supports: the largest
  /// growth of a particle–support overlap, max over contacts of dn(q + dq) - max(dn(q), 0) [m]
  /// (0 when no contact closes further). Over every particle of the state (with MPI the caller
  /// takes the largest over the ranks).
  double support_approach(const std::vector<double>& q, const std::vector<double>& dq) const;

  /// Takes the increment q: positions, orientations and every history advance to it in `s`
  /// (the committed state this System was built from), and the supports' reactions are stored.
  /// With `owned` (a distributed run's slab): only the pairs with an owned end advance their
  /// history (the others are left as they were), and the reactions are those of the owned
  /// particles (the caller adds the ranks').
  void commit(const std::vector<double>& q, State& s,
              const std::vector<std::uint8_t>& owned = {}) const;

  /// The failure ratio (laws/bond_pair.hpp, FailureRatio) of every bond at the trial increment
  /// q, from the loads the law's update gives it there: out[pair id] for the intact bonds whose
  /// first end this rank owns (`owned`; empty: all), -inf for the others (broken, or counted by
  /// another rank). Pair ids as in bond_pair(). Ratios only; nothing is committed.
  void bond_ratios(const std::vector<double>& q, const std::vector<std::uint8_t>& owned,
                   std::vector<laws::FailureRatio>& out) const;
  /// The bonds' pair ids: table t's bond k is bonds_before(t) + k; bond_count() in all.
  std::size_t bonds_before(std::size_t table) const { return table_offset_[table]; }
  std::size_t bond_count() const { return contacts_offset_; }

  std::size_t particles() const { return n_; }
  std::size_t candidate_contacts() const { return contacts_.size(); }

 private:
  const Model& m_;
  const State& s0_;
  SystemOptions opt_;
  std::size_t n_;
  Contacts contacts_;  // candidate unbonded pairs with the committed tangential history

  // The pairs are numbered across the bond tables, in their order, and then the candidates:
  // pair id = table_offset_[t] + k for bond k of table t, contacts_offset_ + k for candidate k.
  std::vector<std::size_t> table_offset_;
  std::size_t contacts_offset_ = 0;
  std::vector<std::shared_ptr<const void>> contexts_;  // [tables] each law's Context (laws)

  // The evaluation's blocks of consecutive rows for the thread team (quasi_static/row_blocks.hpp),
  // made at the first evaluation with a given `owned`: a block sums into its own rows the loads
  // of every pair with an owned end in it, in pair order, and then those of the supports. Only
  // the block of a pair's first owned end writes its tangent.
  struct Blocks {
    std::vector<std::uint8_t> owned;  // the flags they were made for
    RowBlocks rows;                    // rows: particles; items: pair ids with an owned end
    std::vector<std::uint32_t> slot;   // [pair ids] its entry in Evaluation::pairs, or kNone
    std::size_t slots = 0;             // entries of Evaluation::pairs
    bool made = false;
  };
  static constexpr std::uint32_t kNone = 0xffffffffu;
  mutable Blocks blocks_;
  const Blocks& blocks_for(const std::vector<std::uint8_t>& owned) const;
  // f(pair id, i, j) for every pair an evaluation with `owned` evaluates (an intact bond or a
  // candidate with an owned end), in id order.
  template <class F>
  void each_evaluated_pair(const std::vector<std::uint8_t>& owned, F&& f) const;

  // The pairs `ids` (increasing) evaluated into the rows [r0, r1) that `mine` accepts: loads
  // (the rows zeroed first), the tangent entries whose slot this block writes, the advanced
  // histories into `bonds` / `contacts` when given. Returns the touching candidates it wrote.
  template <class Mine, class Writes>
  std::size_t eval_pairs(const std::vector<double>& q, bool tangent, const std::uint32_t* ids,
                         const std::uint32_t* ids_end, const Mine& mine, const Writes& writes,
                         const std::vector<std::uint32_t>* slot, Evaluation& out, BondSet* bonds,
                         Contacts* contacts) const;
  // The support contacts of the rows [r0, r1) that `mine` accepts: loads, springs and self
  // blocks appended in particle order, the bodies' reactions summed in particle order.
  template <class Mine>
  void eval_supports(const std::vector<double>& q, bool tangent, std::uint32_t r0, std::uint32_t r1,
                     const Mine& mine, Evaluation& out) const;

  // The work shared by evaluate and commit; writes the advanced histories into `bonds`,
  // `contacts` when given.
  void run(const std::vector<double>& q, bool tangent, Evaluation& out,
           const std::vector<std::uint8_t>& owned, BondSet* bonds, Contacts* contacts) const;
};

}  // namespace flexdem::quasi_static
