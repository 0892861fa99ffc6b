#pragma once
// The rigid modes of a beam on frictionless cylinders, which the static solve holds by
// constraints (newton.hpp): frictionless cylinders hold the beam neither in x and y nor against
// a turn about z. As the explicit run removes the mass-weighted mean x and y velocity and the
// rigid yaw rate after every step (tests_virtual/bending.hpp), the static solve constrains the
// mass-weighted mean x and y displacement and the rigid yaw angle (about the centre of mass,
// the particles' own turns included) to zero, and also the rigid roll about x, which a beam
// resting on one particle per support has no stiffness against (the reaction is a pure moment
// about x and changes no support force). The residual is taken without the constraints'
// reactions (their Lagrange multipliers: the rigid resultant spread over the particles in
// proportion to mass and inertia).
#include <cstdint>
#include <vector>

#include "core/particles.hpp"

namespace flexdem::quasi_static {

/// The rigid modes the constraints hold (exposed for tests): translation in x and y, the turn
/// about z (yaw) and the turn about x (roll), both through the centre of mass, with the particles'
/// own turns. Constraint k is c_k = M n_k (M: masses and inertias, n_k: the mode), so c_k . q is
/// the mass-weighted rigid displacement of q in mode k.
struct DriftModes {
  static constexpr int kModes = 4;
  /// Modes at the particles' positions, or at the positions moved by q [6 n] when given. The
  /// centre of mass and the Gram matrix are over every particle: each rank adds those it owns
  /// (owned empty: every particle; collective with MPI).
  /// `loose` (empty: none): particles left out of the modes, [n] 1 for each; Newton passes the
  /// ones no intact bond holds (debris, newton.cpp), which the constraints' reactions, spread
  /// over the beam as a rigid acceleration, would otherwise load with a share no spring of
  /// theirs can balance.
  DriftModes(const Particles& p, const std::vector<std::uint8_t>& owned,
             const std::vector<double>* q = nullptr, std::vector<std::uint8_t> loose = {});
  /// Removes from q its rigid part in the mass metric: q <- q - N G^-1 N^T M q.
  void project_displacement(std::vector<double>& q) const;
  /// Removes from the loads f the constraints' reactions: f <- f - M N G^-1 N^T f.
  void project_load(std::vector<double>& f) const;
  void constraint(int k, std::vector<double>& c) const;
  /// c_k . q over every particle (each rank adds its owned ones; collective with MPI).
  double apply(const std::vector<double>& q, int k) const;

 private:
  void mode(std::size_t a, double (&n)[kModes][6]) const;  // zero for a loose particle
  bool in(std::size_t a) const {  // owned here and in the modes
    return (owned_.empty() || owned_[a] != 0) && (loose_.empty() || loose_[a] == 0);
  }
  double px(std::size_t a) const { return p_.x[a] + (q_ ? (*q_)[6 * a] : 0.0); }
  double py(std::size_t a) const { return p_.y[a] + (q_ ? (*q_)[6 * a + 1] : 0.0); }
  double pz(std::size_t a) const { return p_.z[a] + (q_ ? (*q_)[6 * a + 2] : 0.0); }
  const Particles& p_;
  const std::vector<double>* q_;
  std::vector<std::uint8_t> owned_;  // a copy: callers pass temporaries
  std::vector<std::uint8_t> loose_;  // [n] 1: not in the modes; empty: none
  double X_ = 0, Y_ = 0, Z_ = 0;
  double G_[kModes][kModes];
};

}  // namespace flexdem::quasi_static
