#pragma once
// What every bond law sees and returns, so one generic loop (step/bond_stage.hpp) drives any of
// them: the relative kinematics of the two particles, and the force on j with the moments on both.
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

// A bond law L provides, besides its formulas (laws/parallel_bond.hpp is the model):
//   enum Column {..., n_columns};  static constexpr std::array<Field, n_columns> fields;
//   struct Context;   what the loop needs besides the columns, from the Model and the table,
//                     once per evaluation (Context context(const Model&, const Table&));
//   template <bool Fail, class Cols> static void eval_row(Cols& c, std::size_t k,
//       const BondGeometry& g, const Context& x, double dt, BondLoad& out,
//       double& margin_normal, double& margin_shear);
//                     one bond: read its parameters and history from the columns (c[col][k]),
//                     evaluate, write the history back; with Fail, also the failure margins
//                     (>= 0: broken), else leave them alone. Branch-free, always inlined.
//   static constexpr bool can_fail;  whether the law has strengths at all
//   static bool failure_possible(const Table&); some intact bond can break
// and registers itself in core/bond_laws.hpp.

}  // namespace flexdem::laws
