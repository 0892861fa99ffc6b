#pragma once
// Bond failure in quasi-static equilibrium (docs/static-fracture.md): what the static run
// (static_run.hpp) needs to find the load level at which the next bond breaks and to break it.
//
// The failure check is the law's own (laws/bond_pair.hpp, failure_ratio_at): at an equilibrium
// every intact bond has a failure ratio r (spec §8: r = max(sigma_max/sigma_c, tau_max/tau_c)
// for the parallel bond), and it breaks when r >= 1. Between two equilibria of the same bonds at
// load levels a < b the ratio of each bond is interpolated linearly; the next break is where the
// first interpolated ratio reaches 1 (crossing_level). For a linear elastic network every ratio
// is an affine function of the level and the interpolation is exact; the contacts' Hertz law and
// the turn of the bonds' loads with their normals make it nearly so, and the search
// (StaticRun::find_break) solves again at the level found until the largest ratio there is 1
// within the tolerance.
//
// Vectors of ratios are indexed by pair id (System::bond_ratios); with MPI each rank holds the
// ratios of the bonds whose first end it owns, and every function here is collective.
#include <cstdint>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"
#include "laws/bond_pair.hpp"
#include "quasi_static/system.hpp"
#include "step/bond_breaks.hpp"

namespace flexdem::quasi_static {

using Ratios = std::vector<laws::FailureRatio>;

/// The largest failure ratio over every rank (-inf without intact breakable bonds).
double max_ratio(const Ratios& r);

/// The level in [a, b] at which the first bond's ratio, interpolated linearly between its ratio
/// ra at level a and rb at level b, reaches 1: min over the bonds with ra < 1 <= rb of
/// a + (1 - ra) (b - a) / (rb - ra). Levels may be given in either order (a > b: unloading);
/// returns b when no bond crosses (collective).
double crossing_level(double a, const Ratios& ra, double b, const Ratios& rb);

/// Where a break happened, for its record.
struct BreakPlace {
  std::int64_t increment;  // breaks.csv's `step`: the load increment it happened in
  double time_s;           // the protocol's time at the level
  int event;               // the break event (1, 2, ...)
  double level;            // the protocol's load level (bending: the upper support's dz [m])
  double force_N;          // the protocol's force there (bending: the upper support's)
};

/// One broken bond of a static run: the explicit run's record plus where it broke.
struct StaticBreak {
  BondBreak bond;
  double ratio;  // its failure ratio at the break (1 within the tolerance for the critical one)
  BreakPlace at;
};

/// Breaks, in the committed state s at whose equilibrium the ratios r were taken (by the System
/// `sys` made from it), every intact bond with r >= threshold (the caller's threshold is within
/// the break tolerance of the largest ratio: the event's bonds break together), listed in table
/// and particle-id order, the same list on every rank; each rank breaks the copies it holds. Adds the springs' energy to s.energy.fracture (the whole list's, on
/// every rank). Returns the breaks in that order.
std::vector<StaticBreak> break_bonds_at(State& s, const System& sys, const Ratios& r,
                                        double threshold, const BreakPlace& at);

}  // namespace flexdem::quasi_static
