#pragma once
// The lattice beam of the failure tests: 45 x 6 x 6 simple-cubic spheres (d = 32 um, r = 15 um,
// kn = 1e15 N/m^3, kn/kt = 1.16, rb = 11 um, bonded up to a 3 um gap) of uniform strength
// sigma_c = tau_c = 15 MPa, in 3-point bending over L = 40 d (L/h = 6.7) at real density. The
// explicit test (tests/physics/step/test_bond_failure.cpp) and the static one
// (tests/physics/tests_virtual/test_bending_static_fracture.cpp) bend the same beam.
#include "support/scenes.hpp"
#include "tests_virtual/bending.hpp"

namespace flexdem::testing {

struct FailureLattice {
  static constexpr double kD = 32e-6, kR = 15e-6, kKn = 1e15, kKt = 1e15 / 1.16, kRb = 11e-6;
  static constexpr int kNx = 45, kNc = 6;  // spheres along x; along y and z
  static constexpr double kSpan = 40;      // span over d
  static constexpr double kSigmaC = 15e6, kTauC = 15e6;
  Model m = alumina_model(0.0, 0.9, 0.0, 2e-6);
  State s;
  bending::Spec spec;
  /// The beam with its supports (add_supports) and the model's pairs finalised; the test's
  /// dz_max [m].
  explicit FailureLattice(double dz_max_m) {
    bonded_lattice(m, s, {kNx, kNc, kNc}, kD, kR, kKn, kKt, kRb, 3e-6);
    using L = Bonds::Law;
    s.bonds.parallel().col[L::col_sigma_c].assign(s.bonds.size(), kSigmaC);
    s.bonds.parallel().col[L::col_tau_c].assign(s.bonds.size(), kTauC);
    spec.span_m = kSpan * kD;
    spec.a_m = 0.5 * spec.span_m;
    spec.v_load_m_s = spec.v_approach_m_s = 10e-3;
    spec.dz_max_m = dz_max_m;
    bending::add_supports(spec, m, s);
    m.finalize_pairs(0.9, 0.0);
  }
};

}  // namespace flexdem::testing
