#pragma once
// The failure stage (spec §8): at the end of a step, the bonds that the bond stage found past
// their strength break, all of them, in bond-id order (the order of the bond table). A broken
// bond keeps its row (intact = 0) and carries nothing from the next step on; its pair is no
// longer excluded from the Verlet list, so it becomes an ordinary Hertz–Mindlin contact whenever
// the physical radii touch, with tangential history from zero.
//
// Why at the end of the step and all at once: the decision then depends only on the state at
// the end of the step, never on the order in which threads evaluated bonds, and a bond whose
// neighbour breaks in the same step is judged on the same loads as its neighbour was. The loads
// of the step in which a bond breaks were still applied (they are those the bond carried when
// its stress crossed the strength).
#include <cstdint>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"
#include "laws/parallel_bond.hpp"

namespace flexdem {

struct Workspace;

/// One broken bond, as breaks.csv records it.
struct BondBreak {
  std::int64_t step;       // step at whose end it broke
  double time_s;           // time at the end of that step [s]
  std::int64_t id_i, id_j; // particle ids
  std::size_t bond;        // row in the bond table
  double x, y, z;          // bond point, the middle of the gap [m]
  laws::ParallelBond::Failure mode;
  double sigma_max_Pa, tau_max_Pa;  // rim stresses at the break (spec §8)
  double energy_J;                  // elastic energy of the springs, lost with the bond
};

/// Breaks every intact bond the last bond evaluation flagged (Workspace::bond_pending), in bond
/// order, appending to w.breaks (cleared first) and adding the springs' energy to
/// s.energy.fracture. Returns the number broken. The caller rebuilds the exclusions.
std::size_t break_bonds(const Model& m, State& s, Workspace& w);

}  // namespace flexdem
