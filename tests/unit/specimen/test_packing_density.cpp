// Nested-cuboid packing density (spec §4.4): exact values on touching-sphere lattices when the
// cuboid faces lie between lattice planes, particles counted wholly by their centres, and the
// default cuboid sizes.
#include "specimen/packing_density.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "scene/lattice.hpp"

namespace flexdem::specimen {
namespace {

constexpr double kA = 32e-6;  // lattice period [m]
const double kPi = std::numbers::pi;

/// Cubes of m periods: a cube of whole periods whose faces avoid every lattice plane holds
/// exactly (sites per cell) * m^3 sites, so its density is the lattice's.
std::vector<std::array<double, 3>> cubes(std::initializer_list<int> ms) {
  std::vector<std::array<double, 3>> out;
  for (int m : ms) out.push_back({m * kA, m * kA, m * kA});
  return out;
}

Particles lattice(const char* type, std::int64_t n, double radius) {
  LatticeSpec s;
  s.type = type;
  s.n = {n, n, n};
  s.spacing_m = kA;
  s.radius_m = radius;
  Particles p;
  add_lattice(s, p);
  return p;
}

void expect_all(const PackingDensity& r, double expected) {
  ASSERT_FALSE(r.density.empty());
  for (std::size_t k = 0; k < r.density.size(); ++k)
    EXPECT_NEAR(r.density[k], expected, 0.005 * expected) << "cuboid " << k;
  EXPECT_NEAR(r.mean, expected, 0.005 * expected);
}

TEST(PackingDensity, simple_cubic_touching_spheres_give_pi_over_6) {
  // Sites at k a, k = -5..5 (11 per axis, centred at the origin). Odd numbers of periods
  // centred on a site, and even numbers centred between sites, put every face at a half period
  // from the planes.
  const Particles p = lattice("simple_cubic", 11, kA / 2);
  expect_all(nested_cuboid_density(p, {0, 0, 0}, cubes({3, 5, 7, 9})), kPi / 6);
  expect_all(nested_cuboid_density(p, {kA / 2, kA / 2, kA / 2}, cubes({2, 4, 6, 8})), kPi / 6);
  // Non-cubic cuboids too.
  expect_all(nested_cuboid_density(p, {0, 0, 0}, {{3 * kA, 5 * kA, 9 * kA}, {9 * kA, 1 * kA, 7 * kA}}),
             kPi / 6);
}

TEST(PackingDensity, fcc_touching_spheres_give_0_7405) {
  // Lattice planes every half period, at multiples of a/2 from the centre site; centring the
  // cuboids a quarter period off puts every face between two planes.
  const Particles p = lattice("fcc", 9, kA * std::numbers::sqrt2 / 4);
  const double q = kA / 4;
  const PackingDensity r = nested_cuboid_density(p, {q, q, q}, cubes({2, 3, 4, 5, 6}));
  expect_all(r, kPi * std::numbers::sqrt2 / 6);
  EXPECT_NEAR(r.mean, 0.7405, 0.005 * 0.7405);
}

TEST(PackingDensity, bcc_touching_spheres_give_pi_sqrt3_over_8) {
  const Particles p = lattice("bcc", 9, kA * std::numbers::sqrt3 / 4);
  const double q = kA / 4;
  expect_all(nested_cuboid_density(p, {q, q, q}, cubes({2, 4, 6})), kPi * std::numbers::sqrt3 / 8);
}

TEST(PackingDensity, reports_the_cuboids_used_and_the_mean_of_their_densities) {
  Particles p;
  p.add(1, {0, 0, 0}, 1.0, 1.0, 1.0);
  const std::vector<std::array<double, 3>> sizes{{4, 4, 4}, {2, 4, 8}};
  const PackingDensity r = nested_cuboid_density(p, {0, 0, 0}, sizes);
  EXPECT_EQ(r.cuboids_m, sizes);
  ASSERT_EQ(r.density.size(), 2u);
  const double v = 4.0 / 3.0 * kPi;
  EXPECT_DOUBLE_EQ(r.density[0], v / 64);
  EXPECT_DOUBLE_EQ(r.density[1], v / 64);
  EXPECT_DOUBLE_EQ(r.mean, v / 64);
  const PackingDensity r2 = nested_cuboid_density(p, {0, 0, 0}, {{4, 4, 4}, {2, 2, 2}});
  EXPECT_DOUBLE_EQ(r2.mean, 0.5 * (v / 64 + v / 8));
}

TEST(PackingDensity, a_particle_is_counted_wholly_by_its_centre_only) {
  // Cuboid [-1, 1)^3. A sphere of radius 0.8 centred at x = 0.9 sticks far out but counts fully;
  // one centred at x = -1.1 reaches well inside but counts not at all.
  Particles p;
  p.add(1, {0.9, 0, 0}, 0.8, 0.8, 1.0);
  p.add(2, {-1.1, 0, 0}, 0.8, 0.8, 1.0);
  p.add(3, {0, 0, 1.05}, 0.5, 0.5, 1.0);
  const PackingDensity r = nested_cuboid_density(p, {0, 0, 0}, {{2, 2, 2}});
  EXPECT_DOUBLE_EQ(r.density[0], 4.0 / 3.0 * kPi * 0.8 * 0.8 * 0.8 / 8);
}

TEST(PackingDensity, cuboid_is_half_open_so_a_centre_on_the_lower_face_counts_and_upper_not) {
  Particles p;
  p.add(1, {-1, 0, 0}, 0.1, 0.1, 1.0);  // on the lower x face: inside
  p.add(2, {0, 1, 0}, 0.2, 0.2, 1.0);   // on the upper y face: outside
  const PackingDensity r = nested_cuboid_density(p, {0, 0, 0}, {{2, 2, 2}});
  EXPECT_DOUBLE_EQ(r.density[0], 4.0 / 3.0 * kPi * 0.001 / 8);
}

TEST(PackingDensity, uses_the_physical_radius_not_the_contact_radius) {
  Particles p;
  p.add(1, {0, 0, 0}, 0.5, 0.6, 1.0);
  const PackingDensity r = nested_cuboid_density(p, {0, 0, 0}, {{2, 2, 2}});
  EXPECT_DOUBLE_EQ(r.density[0], 4.0 / 3.0 * kPi * 0.125 / 8);
}

TEST(PackingDensity, rejects_missing_or_nonpositive_cuboids) {
  Particles p;
  EXPECT_THROW(nested_cuboid_density(p, {}, {}), std::invalid_argument);
  EXPECT_THROW(nested_cuboid_density(p, {}, {{1, 0, 1}}), std::invalid_argument);
  EXPECT_THROW(nested_cuboid_density(p, {}, {{1, 1, -1}}), std::invalid_argument);
}

TEST(PackingDensity, default_cuboids_are_nested_and_keep_two_d50_from_the_walls) {
  const std::array<double, 3> box{4.27e-3, 235e-6, 256e-6};  // reference beam (spec §4.3)
  const double d50 = 31e-6;
  const auto c = default_cuboids(box, d50);
  ASSERT_EQ(c.size(), 5u);
  for (std::size_t k = 0; k < c.size(); ++k)
    for (int a = 0; a < 3; ++a) {
      EXPECT_LE(c[k][a], box[a] - 4 * d50 + 1e-18) << "cuboid " << k << " axis " << a;
      EXPECT_GT(c[k][a], 0.5 * (box[a] - 4 * d50));
      if (k > 0) {
        EXPECT_GT(c[k][a], c[k - 1][a]);
      }
    }
  // The largest fills the box inside the margins.
  EXPECT_NEAR(c.back()[2], 256e-6 - 4 * d50, 1e-18);
  EXPECT_THROW(default_cuboids({1e-3, 1e-3, 100e-6}, 25e-6), std::invalid_argument);
  EXPECT_THROW(default_cuboids(box, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace flexdem::specimen
