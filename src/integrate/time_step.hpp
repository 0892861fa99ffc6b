#pragma once
// Stable time step estimate (spec §5 "Time step"). For each mode the critical step of a mass on
// springs is 2/omega_max. omega_max^2 is bounded above by the largest row sum of the
// mass-normalised stiffness matrix (Gershgorin), so the estimate is safe for coupled particles,
// including the both-ends-move case of a bond, without assuming equal sizes:
//   translation: sum over springs k (1/m_i + 1/sqrt(m_i m_j))
//   rotation:    sum over bonds of the rotational stiffness kt A l^2 + kn I_b + kt J, normalised
//                by I_i and sqrt(I_i I_j), plus the translation-rotation coupling kt A l.
// Hertz contacts are evaluated at a reference overlap (their stiffness grows as sqrt(overlap)).
// The Rayleigh step alone does not cover bonds (spec §5), so it is not used.
#include <string>

#include "core/model.hpp"
#include "core/state.hpp"

namespace flexdem {

struct TimeStepEstimate {
  double bond_translational_s = 0;  // 2/omega bound of bond translational modes (inf if none)
  double bond_rotational_s = 0;     // rotational modes
  double contact_s = 0;             // Hertz particle contacts at the reference overlap
  double body_s = 0;                // Hertz body contacts at the reference overlap
  double critical_s = 0;            // bound of the combined system (translational rows summed)
  double safety = 0;
  double dt_s = 0;                  // safety * critical_s
  std::string limiting;             // which mode limits
};

/// overlap_ref_frac: Hertz stiffnesses are taken at overlap = max(current largest overlap,
/// overlap_ref_frac * smaller radius). Candidate contact pairs are those of the current Verlet list
/// (call after an Engine was constructed on the state).
TimeStepEstimate estimate_time_step(const Model& m, const State& s, double safety,
                                    double overlap_ref_frac);

}  // namespace flexdem
