#pragma once
// Bond creation (spec §3 "Creation", §4.5): a bond joins every pair whose contact radii overlap,
// r_i^c + r_j^c - |x_j - x_i| >= 0, or (rule "gap") whose physical surface gap is at most max_gap.
#include <cstdint>
#include <string>

#include "core/model.hpp"
#include "core/state.hpp"

namespace flexdem {

struct BondSpec {
  double kn_N_m3 = 1e15;
  double kt_N_m3 = 1e15 / 1.16;
  double radius_m = 11e-6;
  std::string rule = "contact_radius";  // contact_radius | gap
  double max_gap_m = 0;                 // with rule "gap"
};

/// The surface gap [m] at which the rule "gap" bonds `target` pairs: the target-th smallest gap
/// |x_j - x_i| - r_i - r_j over all pairs, searched up to `max_gap_m`. Throws
/// std::invalid_argument when fewer than `target` pairs lie within max_gap_m.
double gap_for_bond_count(const Particles& p, std::size_t target, double max_gap_m);

/// Replaces s.bonds by the bonds the rule selects, each with zero loads and its current normal.
/// Returns the number of bonds.
std::size_t create_bonds(const Model& m, State& s, const BondSpec& spec);

}  // namespace flexdem
