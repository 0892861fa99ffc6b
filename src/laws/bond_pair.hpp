#pragma once
// What every bond law sees and returns, so one generic loop (step/bond_stage.hpp) and every
// consumer of bonds (the dt estimate, the Voigt bound, particle loads, energies, the failure
// stage, files) drive any of them: the relative kinematics of the two particles, the force on j
// with the moments on both, and the law's per-row functions listed below.
#include <cstdint>

namespace flexdem::laws {

/// Relative kinematics of a bonded pair; i -> j.
struct BondGeometry {
  double dx, dy, dz;     // x_j - x_i [m]
  double ri, rj;         // physical radii [m]
  double dvx, dvy, dvz;  // v_j - v_i [m/s]
  double wix, wiy, wiz;  // omega_i [rad/s]
  double wjx, wjy, wjz;  // omega_j [rad/s]
};

/// Loads of a bond: force on j (the force on i is its negative) and the moments on i and j.
struct BondLoad {
  double fx, fy, fz;     // F_j [N]
  double mix, miy, miz;  // M_i [N m]
  double mjx, mjy, mjz;  // M_j [N m]
};

/// How a bond fails; the values are those of breaks.csv and the failure flags.
enum class BondFailure : std::uint8_t { none = 0, tension = 1, shear = 2 };

/// The two measures a law's failure check compares with its strengths, as breaks.csv records
/// them: for the parallel bond the rim stresses sigma_max, tau_max [Pa] (spec §8); a law whose
/// strength is a force records that force [N] as `normal` and 0 as `shear`.
struct FailureMeasures {
  double normal, shear;
};

/// How far a bond is from breaking, as the quasi-static solver's event search needs it
/// (quasi_static/break_events.hpp): the largest ratio of a failure measure to its strength
/// (>= 1: the law's failure check holds; 0 for an unbreakable bond, negative in compression) and
/// the mode a break at that ratio has.
struct FailureRatio {
  double ratio;
  BondFailure mode;
};

/// Arms from the centres to the bond point in the middle of the gap [m] (spec §3 geometry): the
/// point where every law of two spheres acts.
inline void bond_arms(double dist, double ri, double rj, double& li, double& lj) {
  const double gap = dist - ri - rj;
  li = ri + 0.5 * gap, lj = rj + 0.5 * gap;
}

// A bond law L is one header (laws/parallel_bond.hpp is the model, laws/linear_spring.hpp the
// smallest) plus one registration line in core/bond_laws.hpp. It provides:
//   static constexpr std::string_view name;  the law's name in files ("parallel", ...)
//   enum Column {..., n_columns};  static constexpr std::array<Field, n_columns> fields;
//                     its columns: parameters first, then history (laws/field.hpp)
//   template <class Row> static void swap_ends(Row&);  turn a row around when i and j swap
//   struct Cached;  static Cached cache(const Table&);  derived when the table changes
//   struct Context; static Context context(const Model&, const Cached&);  per evaluation
//   template <class F> static void with_variant(const Context&, F&&);  compile-time variants
//   template <bool Fail, class Variant, class Cols> static void eval_row(Cols& c, std::size_t k,
//       const BondGeometry& g, const Context& x, Variant, double dt, BondLoad& out,
//       double& margin_normal, double& margin_shear);
//                     one bond of the vectorised loop: parameters and history from c[col][k],
//                     evaluate, history back; with Fail, the failure margins (>= 0: broken).
//                     Branch-free, always inlined.
//   static constexpr bool can_fail;  template <class Table> static bool failure_possible(...);
//   static BondFailure failure_mode(double margin_normal, double margin_shear);
// and, per row k of the columns c (all at the stored history, no step taken):
//   static PairSprings springs_at(c, k);         the bond's springs (dt estimate)
//   static PairSprings tangent_springs_at(c, k, double ov, const Context&);
//                     the springs of the tangent stiffness at physical overlap ov, including
//                     any contact part (Voigt bound; the 12 x 12 block via pair_tangent)
//   static double spring_energy_at(c, k);        elastic energy of the bond's springs [J]
//   static double contact_energy_at(c, k, double ov, const Context&);  of its contact part [J]
//   static double compressive_force_at(c, k, double ov, const Context&);  normal force [N],
//                     positive in compression (force network, particle loads)
//   static FailureMeasures failure_measures_at(c, k);  what the failure check compared
//   static FailureRatio failure_ratio_at(c, k);  the largest measure over its strength, and
//                     the mode: ratio >= 1 exactly where failure_mode gives a break (up to the
//                     rounding of the division)

}  // namespace flexdem::laws
