// The affine (Voigt) bound from a bond list (spec §6): exact for a simple-cubic lattice up to the
// finite-size factor (n_x - 1)/n_x.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "analysis/voigt.hpp"
#include "scene/bonding.hpp"
#include "scene/lattice.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

TEST(VoigtBound, simple_cubic_lattice_gives_kn_A_over_l_times_finite_size_factor) {
  const Model m = testing::alumina_model(1e-9);
  State s;
  LatticeSpec ls;
  ls.n = {30, 6, 6};
  ls.spacing_m = 32e-6;
  ls.radius_m = 15e-6;
  add_lattice(ls, s.particles);
  BondSpec bs;
  bs.rule = "gap", bs.max_gap_m = 3e-6, bs.kn_N_m3 = 1e15, bs.kt_N_m3 = 1e15 / 1.16;
  bs.radius_m = 11e-6;
  ASSERT_EQ(create_bonds(m, s, bs), 29u * 36 + 2 * 30u * 5 * 6);
  const double V = 30 * 6 * 6 * std::pow(32e-6, 3);
  const VoigtBound v = voigt_bound(m, s, V);
  const double E_lattice = 1e15 * std::numbers::pi * 11e-6 * 11e-6 / 32e-6;
  EXPECT_NEAR(v.E_x_Pa, E_lattice * 29.0 / 30.0, 1e-9 * E_lattice);
  // No coupling between normal strains on the axes (Poisson ratio 0).
  EXPECT_NEAR(v.C[0][1], 0.0, 1e-12 * E_lattice);
}

}  // namespace
}  // namespace flexdem
