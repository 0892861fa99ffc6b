#pragma once
// What every contact law sees and returns, so the generic contact stage (step/contact_stage.hpp)
// drives any of them over the Verlet candidate pairs: the relative kinematics of the two
// particles (with the effective mass, for damping) and the loads on both with the energy the
// step dissipated.
namespace flexdem::laws {

/// Relative kinematics of a candidate pair; i -> j.
struct ContactGeometry {
  double dx, dy, dz;     // x_j - x_i [m]
  double ri, rj;         // radii used for contact (contact or physical) [m]
  double dvx, dvy, dvz;  // v_j - v_i [m/s]
  double wix, wiy, wiz;  // omega_i [rad/s]
  double wjx, wjy, wjz;  // omega_j [rad/s]
  double m_eff;          // m* = m_i m_j/(m_i+m_j) [kg]
};

/// Loads of a contact: force on j (i gets the negative), the moments on i and j, and the energy
/// dissipated in the step.
struct ContactLoad {
  double fx, fy, fz;     // force on j [N]
  double mix, miy, miz;  // moment on i [N m]
  double mjx, mjy, mjz;  // moment on j [N m]
  double dissipated;     // [J] (damping and slip)
};

// A contact law C (laws/hertz_mindlin.hpp is the model) provides:
//   struct Params; template <class PairParams> static Params params(const PairParams&);
//                     its parameters from the model's pair table (core/model.hpp)
//   struct History; template <class Contacts> static History history_at(const Contacts&, k);
//   template <class Contacts> static void store_history(Contacts&, k, const History&);
//                     the pair's history in the contact list (what survives a Verlet rebuild)
//   static void eval(const ContactGeometry&, const Params&, History&, double dt, ContactLoad&);
//                     pure, no I/O, no allocation, no virtual call; dt = 0 evaluates the loads
//                     without advancing the history
// and the stage is step/contact_stage.hpp's contact_stage<C>.

}  // namespace flexdem::laws
