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
#include "laws/bond_pair.hpp"
#include <string_view>

namespace flexdem {

struct Workspace;

/// One broken bond, as breaks.csv records it.
struct BondBreak {
  std::int64_t step;       // step at whose end it broke
  double time_s;           // time at the end of that step [s]
  std::int64_t id_i, id_j; // particle ids
  std::string_view law;    // the law's name (its table)
  std::size_t bond;        // row in the law's table
  double x, y, z;          // bond point, the middle of the gap [m]
  laws::BondFailure mode;
  /// What the failure check compared (laws::FailureMeasures): the rim stresses [Pa] of a
  /// parallel bond (spec §8), the force [N] of a law with a force strength.
  double sigma_max_Pa, tau_max_Pa;
  double energy_J;                  // elastic energy of the springs, lost with the bond
};

/// The bond point of particles i -> j, the middle of the gap (spec §3 geometry) [m]: where
/// breaks.csv places a broken bond.
Vec3 bond_point(const Particles& p, std::uint32_t i, std::uint32_t j);

/// Breaks every intact bond the last bond evaluation flagged (BondTableWork::pending), table by
/// table in registration order and in bond order within a table, appending to w.breaks
/// (cleared first) and adding the springs' energy to s.energy.fracture. Returns the number
/// broken. The caller rebuilds the exclusions.
std::size_t break_bonds(const Model& m, State& s, Workspace& w);

}  // namespace flexdem
