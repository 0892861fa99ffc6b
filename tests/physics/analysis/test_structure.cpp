// Structure figures (analysis/structure.hpp) on perfect lattices, whose coordination numbers,
// neighbour shells, fabric and solid fraction are known exactly, and on small hand-made sets for
// the gap histogram, the spherical-segment slab volumes and the eigen solver.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "analysis/structure.hpp"
#include "scene/bonding.hpp"
#include "scene/lattice.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kA = 32e-6;  // cubic cell edge [m]

struct Specimen {
  State s;
  std::array<double, 3> box_m{};  // the physical envelope of the block, centred at the origin
};

/// n sites per axis of a simple cubic, BCC or FCC block (scene/lattice.hpp) of equal spheres of
/// radius r, every pair whose centres are at most `reach` apart bonded.
Specimen lattice(const std::string& type, int n, double r, double reach) {
  Specimen sp;
  LatticeSpec ls;
  ls.type = type;
  ls.n = {n, n, n};
  ls.spacing_m = kA;
  ls.radius_m = r;
  add_lattice(ls, sp.s.particles);
  BondSpec bs;
  bs.rule = "gap";
  bs.max_gap_m = reach - 2 * r;
  create_bonds(testing::alumina_model(1e-9), sp.s, bs);
  for (double& side : sp.box_m) side = (n - 1) * kA + 2 * r;
  return sp;
}

Structure measure(const Specimen& sp, const StructureParams& prm = {}) {
  return structure(sp.s.particles, sp.s.bonds.parallel(), sp.box_m, prm);
}

/// Number of sites of the infinite lattice at each distance (to 1e-9 a) from a site, up to r_max;
/// every site of these lattices is equivalent.
std::vector<std::pair<double, int>> shells(const std::string& type, double r_max) {
  std::vector<std::array<double, 3>> basis = {{0, 0, 0}};
  if (type == "bcc") basis.push_back({0.5, 0.5, 0.5});
  if (type == "fcc") basis = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  std::vector<double> dist;
  const int m = static_cast<int>(r_max / kA) + 2;
  for (int i = -m; i <= m; ++i)
    for (int j = -m; j <= m; ++j)
      for (int k = -m; k <= m; ++k)
        for (const auto& b : basis) {
          const double d = kA * std::sqrt(std::pow(i + b[0], 2) + std::pow(j + b[1], 2) +
                                          std::pow(k + b[2], 2));
          if (d > 0 && d < r_max) dist.push_back(d);
        }
  std::sort(dist.begin(), dist.end());
  std::vector<std::pair<double, int>> out;
  for (double d : dist)
    if (!out.empty() && d - out.back().first < 1e-9 * kA) ++out.back().second;
    else out.push_back({d, 1});
  return out;
}

/// The g(r) of a lattice: every bin that holds neighbours holds a shell distance; at every bin
/// edge away from the shells the neighbours counted below it are the lattice's sites below it for
/// each centre (every centre sees all of them: the centres lie r_max inside the box); and n g dV
/// summed over the bins below it is that number of sites per centre, whatever n is.
void expect_rdf_at_shells(const Structure& st, const std::string& type,
                          const std::vector<std::pair<double, int>>& named) {
  const Rdf& g = st.rdf;
  ASSERT_GT(g.n_centres, 0);
  const auto all = shells(type, g.r_max_m);
  const double eps = 1e-6 * kA;
  std::int64_t below = 0;
  double ngdv = 0;
  for (std::size_t k = 0; k < g.g.size(); ++k) {
    const double lo = static_cast<double>(k) * g.bin_m, hi = lo + g.bin_m;
    if (g.pairs[k] == 0) {
      EXPECT_EQ(g.g[k], 0.0);
    }
    int sites_in = 0, sites_below = 0;
    bool at_edge = false;
    for (const auto& [d, c] : all) {
      if (d >= lo - eps && d < hi + eps) sites_in += c;
      if (d < hi) sites_below += c;
      at_edge = at_edge || std::fabs(d - hi) < eps;
    }
    if (g.pairs[k] > 0) {
      EXPECT_GT(sites_in, 0) << type << ": neighbours at r = " << g.r_m[k] / kA << " a, no shell";
    }
    below += g.pairs[k];
    ngdv += g.number_density_m3 * g.g[k] * 4.0 / 3.0 * kPi * (hi * hi * hi - lo * lo * lo);
    if (at_edge) continue;
    EXPECT_EQ(below, sites_below * g.n_centres) << type << ": below r = " << hi / kA << " a";
    EXPECT_NEAR(ngdv, sites_below, 1e-9 * sites_below) << type << ": below r = " << hi / kA;
  }
  // The named shells, each in its own bin, in the order of r.
  double last = 0;
  for (const auto& [d, c] : named) {
    const auto k = static_cast<std::size_t>(d / g.bin_m);
    ASSERT_LT(k, g.pairs.size());
    EXPECT_EQ(g.pairs[k], c * g.n_centres) << type << ": shell at " << d / kA << " a";
    EXPECT_GT(g.g[k], 0.0);
    EXPECT_GT(d, last);
    last = d;
  }
}

void expect_isotropic_fabric(const Structure& st) {
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(st.fabric_eigen.values[static_cast<std::size_t>(k)], 1.0 / 3.0, 1e-12);
    EXPECT_NEAR(st.fabric[static_cast<std::size_t>(k)][static_cast<std::size_t>(k)], 1.0 / 3.0,
                1e-12);
  }
}

/// A profile integrates to the solid volume inside the box over the box volume: here, with every
/// sphere inside, the overall solid fraction.
void expect_profile_integrates_to_solid_fraction(const DensityProfile& d, const Specimen& sp) {
  double vs = 0;
  for (double r : sp.s.particles.radius) vs += 4.0 / 3.0 * kPi * r * r * r;
  const double phi = vs / (sp.box_m[0] * sp.box_m[1] * sp.box_m[2]);
  double sum = 0;
  for (double f : d.solid_fraction) sum += f * d.slab_m;
  EXPECT_NEAR(sum / sp.box_m[static_cast<std::size_t>(d.axis)], phi, 1e-12 * phi);
}

TEST(StructureSimpleCubic, inner_particles_have_six_bonds_and_the_surface_the_rest) {
  // 8^3 spheres of r = 0.45 a: d50,3 = 0.9 a, inner margin 1.35 a. A layer k from the face has
  // its centres k a + 0.45 a from it, so layers 1..6 are inner: 6^3 particles with 6 bonds each.
  const Specimen sp = lattice("simple_cubic", 8, 0.45 * kA, 1.1 * kA);
  const Structure st = measure(sp);
  EXPECT_NEAR(st.d50_3_m, 0.9 * kA, 1e-12 * kA);
  EXPECT_NEAR(st.inner_margin_m, 1.35 * kA, 1e-12 * kA);
  EXPECT_EQ(st.n_bonds, 3 * 7 * 64);
  EXPECT_EQ(st.n_inner, 216);
  EXPECT_EQ(st.n_surface, 512 - 216);
  EXPECT_EQ(st.cn_inner, 6.0);
  // 2 n_bonds = 2688 bond ends; the inner particles hold 6 * 216 = 1296 of them.
  EXPECT_DOUBLE_EQ(st.cn_surface, (2688.0 - 1296.0) / 296.0);
  EXPECT_DOUBLE_EQ(st.cn_overall, 2688.0 / 512.0);
}

TEST(StructureSimpleCubic, inner_margin_is_a_parameter) {
  const Specimen sp = lattice("simple_cubic", 8, 0.45 * kA, 1.1 * kA);
  StructureParams prm;
  prm.inner_margin_d50 = 0.4;  // 0.36 a: every centre is at least 0.45 a from the faces
  const Structure all = measure(sp, prm);
  EXPECT_EQ(all.n_inner, 512);
  EXPECT_EQ(all.n_surface, 0);
  EXPECT_DOUBLE_EQ(all.cn_inner, all.cn_overall);
  prm.inner_margin_d50 = 2.5;  // 2.25 a: layers 2..5
  EXPECT_EQ(measure(sp, prm).n_inner, 64);
}

TEST(StructureSimpleCubic, rdf_has_its_peaks_at_a_root2_a_and_root3_a) {
  const Specimen sp = lattice("simple_cubic", 8, 0.45 * kA, 1.1 * kA);
  const Structure st = measure(sp);
  // r_max = 3 d50,3 = 2.7 a; layers 3 and 4 lie at least that far from every face: 2^3 centres.
  EXPECT_EQ(st.rdf.n_centres, 8);
  expect_rdf_at_shells(st, "simple_cubic",
                       {{kA, 6}, {std::sqrt(2.0) * kA, 12}, {std::sqrt(3.0) * kA, 8}});
  // The first neighbours are the first non-empty bin.
  const auto first = std::find_if(st.rdf.pairs.begin(), st.rdf.pairs.end(),
                                  [](std::int64_t c) { return c > 0; });
  EXPECT_EQ(static_cast<std::size_t>(first - st.rdf.pairs.begin()),
            static_cast<std::size_t>(kA / st.rdf.bin_m));
}

TEST(StructureSimpleCubic, fabric_is_isotropic_and_x_bonds_alone_give_eigenvalues_1_0_0) {
  Specimen sp = lattice("simple_cubic", 8, 0.45 * kA, 1.1 * kA);
  expect_isotropic_fabric(measure(sp));
  // Keep only the bonds along x: F = e_x e_x.
  Bonds& b = sp.s.bonds.parallel();
  const Particles& p = sp.s.particles;
  for (std::size_t k = 0; k < b.size(); ++k)
    b.intact[k] = std::fabs(p.x[b.j[k]] - p.x[b.i[k]]) > 0.5 * kA ? 1 : 0;
  const Structure st = measure(sp);
  EXPECT_EQ(st.n_bonds, 7 * 64);
  const auto& e = st.fabric_eigen;
  EXPECT_NEAR(e.values[0], 1.0, 1e-12);
  EXPECT_NEAR(e.values[1], 0.0, 1e-12);
  EXPECT_NEAR(e.values[2], 0.0, 1e-12);
  EXPECT_NEAR(e.vectors[0][0], 1.0, 1e-12);
  EXPECT_NEAR(st.fabric[0][0], 1.0, 1e-12);
  EXPECT_NEAR(st.fabric[1][1] + st.fabric[2][2], 0.0, 1e-12);
  // The inner particles now hold 2 bonds each.
  EXPECT_EQ(st.cn_inner, 2.0);
}

TEST(StructureSimpleCubic, density_profiles_integrate_to_the_overall_solid_fraction) {
  const Specimen sp = lattice("simple_cubic", 8, 0.45 * kA, 1.1 * kA);
  const Structure st = measure(sp);
  expect_profile_integrates_to_solid_fraction(st.profile_y, sp);
  expect_profile_integrates_to_solid_fraction(st.profile_z, sp);
  // Slabs of about d50,3 / 4 = 0.225 a tile the box side 7.9 a: 35 slabs.
  EXPECT_EQ(st.profile_y.solid_fraction.size(), 35u);
  EXPECT_NEAR(st.profile_y.slab_m, 7.9 * kA / 35, 1e-15);
  // The layering: the slabs through the layers' centres are denser than those between layers.
  const auto [lo, hi] = std::minmax_element(st.profile_z.solid_fraction.begin(),
                                            st.profile_z.solid_fraction.end());
  EXPECT_GT(*hi, 0.6);
  EXPECT_LT(*lo, 0.1);
}

TEST(StructureSimpleCubic, every_bonded_gap_is_in_the_histogram) {
  const Specimen sp = lattice("simple_cubic", 8, 0.45 * kA, 1.1 * kA);
  const GapHistogram h = measure(sp).gaps;
  std::int64_t total = h.underflow + h.overflow;
  for (auto c : h.counts) total += c;
  EXPECT_EQ(total, 3 * 7 * 64);
  EXPECT_EQ(h.underflow, 0);
  EXPECT_EQ(h.overflow, 0);
  // Every gap is 0.1 a = 3.2 um: all in the bin [3.0, 3.5) um of the 24 default bins.
  ASSERT_EQ(h.counts.size(), 24u);
  EXPECT_EQ(h.counts[6], 3 * 7 * 64);
  EXPECT_NEAR(h.mean_m, 0.1 * kA, 1e-15);
  EXPECT_NEAR(h.q50_m, 0.1 * kA, 1e-15);
  EXPECT_NEAR(h.min_m, h.max_m, 1e-15);
}

TEST(StructureBcc, inner_cn_is_8_nearest_or_14_within_1_16_spacings) {
  // r = 0.4 a: d50,3 = 0.8 a. Nearest neighbours at sqrt(3)/2 a = 0.866 a (8), the next at a (6).
  const Specimen near = lattice("bcc", 8, 0.4 * kA, 0.93 * kA);
  const Structure s8 = measure(near);
  EXPECT_GT(s8.n_inner, 100);
  EXPECT_EQ(s8.cn_inner, 8.0);
  expect_isotropic_fabric(s8);
  const Specimen both = lattice("bcc", 8, 0.4 * kA, 1.16 * kA);
  const Structure s14 = measure(both);
  EXPECT_EQ(s14.n_inner, s8.n_inner);
  EXPECT_EQ(s14.cn_inner, 14.0);
  EXPECT_LT(s14.cn_surface, 14.0);
  expect_isotropic_fabric(s14);
}

TEST(StructureBcc, rdf_has_its_peaks_at_root3_half_a_and_a) {
  const Structure st = measure(lattice("bcc", 8, 0.4 * kA, 0.93 * kA));
  expect_rdf_at_shells(st, "bcc", {{std::sqrt(3.0) / 2 * kA, 8}, {kA, 6}});
}

TEST(StructureFcc, inner_cn_is_12_fabric_isotropic_profiles_integrate) {
  // r = 0.33 a: d50,3 = 0.66 a; nearest neighbours at a / sqrt(2) = 0.707 a (12), next at a.
  const Specimen sp = lattice("fcc", 7, 0.33 * kA, 0.8 * kA);
  const Structure st = measure(sp);
  EXPECT_GT(st.n_inner, 100);
  EXPECT_EQ(st.cn_inner, 12.0);
  EXPECT_LT(st.cn_surface, 12.0);
  expect_isotropic_fabric(st);
  expect_profile_integrates_to_solid_fraction(st.profile_y, sp);
  expect_profile_integrates_to_solid_fraction(st.profile_z, sp);
  expect_rdf_at_shells(st, "fcc", {{kA / std::sqrt(2.0), 12}, {kA, 6}});
}

TEST(StructureDensityProfile, a_sphere_cut_by_slab_planes_adds_its_spherical_segments) {
  // r = 10 um centred 3 um above a plane: slabs of 10 um get a cap of height 7 um below, the
  // segment between 0 and 10 um, and a cap of height 3 um above. Cap: pi h^2 (3 r - h) / 3.
  const double r = 10e-6, side = 80e-6, t = 10e-6;
  Particles p;
  p.add(0, {0, 3e-6, 0}, r, r, 1.0);
  const DensityProfile d = density_profile(p, {side, side, side}, 1, t);
  ASSERT_EQ(d.solid_fraction.size(), 8u);
  const double slab_v = side * side * t;
  auto cap = [r](double h) { return kPi * h * h * (3 * r - h) / 3; };
  EXPECT_NEAR(d.solid_fraction[3] * slab_v, cap(7e-6), 1e-12 * cap(7e-6));
  EXPECT_NEAR(d.solid_fraction[5] * slab_v, cap(3e-6), 1e-12 * cap(3e-6));
  const double whole = 4.0 / 3.0 * kPi * r * r * r;
  EXPECT_NEAR(d.solid_fraction[4] * slab_v, whole - cap(7e-6) - cap(3e-6), 1e-12 * whole);
  for (std::size_t k : {0u, 1u, 2u, 6u, 7u}) EXPECT_EQ(d.solid_fraction[k], 0.0);
  EXPECT_NEAR(d.centre_m[4], 5e-6, 1e-18);
}

TEST(StructureGaps, overlaps_go_to_the_underflow_and_wide_gaps_to_the_overflow) {
  const Model m = testing::alumina_model(1e-9);
  State s;
  const double r = 15e-6;
  // Pairs along x with gaps -1 um (overlap), 0, 5.2 um, 11.9 um (the last bin), 13 um.
  const double gaps[] = {-1e-6, 0.0, 5.2e-6, 11.9e-6, 13e-6};
  std::uint32_t k = 0;
  for (double g : gaps) {
    const double y = 100e-6 * k;
    s.particles.add(2 * k, {0, y, 0}, r, r, 3980);
    s.particles.add(2 * k + 1, {2 * r + g, y, 0}, r, r, 3980);
    testing::bond(m, s, 2 * k, 2 * k + 1, 1e15, 1e15, 11e-6);
    ++k;
  }
  const Structure st = structure(s.particles, s.bonds.parallel(), {1e-3, 1e-3, 1e-3});
  const GapHistogram& h = st.gaps;
  EXPECT_EQ(h.underflow, 1);
  EXPECT_EQ(h.overlapping, 1);
  EXPECT_EQ(h.overflow, 1);
  EXPECT_EQ(h.counts[0], 1);
  EXPECT_EQ(h.counts[10], 1);
  EXPECT_EQ(h.counts[23], 1);
  EXPECT_NEAR(h.mean_m, (-1e-6 + 0 + 5.2e-6 + 11.9e-6 + 13e-6) / 5, 1e-18);
  EXPECT_NEAR(h.q50_m, 5.2e-6, 1e-18);
  EXPECT_NEAR(h.min_m, -1e-6, 1e-18);
}

TEST(StructureRdf, cell_list_counts_the_same_pairs_as_all_pairs_and_an_ideal_gas_has_g_near_1) {
  // Uniform random centres (an ideal gas, overlaps allowed): g = 1 up to the counting noise, and
  // the cell-list neighbour counts equal an O(N^2) count.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5), rad(9e-6, 11e-6);
  const std::array<double, 3> box{400e-6, 400e-6, 400e-6};
  Particles p;
  for (int k = 0; k < 6000; ++k) p.add(k, {u(rng) * box[0], u(rng) * box[1], u(rng) * box[2]},
                                       rad(rng), rad(rng) + 1e-6, 1.0);
  const Structure st = structure(p, Bonds{}, box);
  const Rdf& g = st.rdf;
  ASSERT_GT(g.n_centres, 100);
  std::vector<std::int64_t> brute(g.pairs.size(), 0);
  for (std::size_t a = 0; a < p.size(); ++a) {
    const double fd = std::min({0.5 * box[0] - std::fabs(p.x[a]), 0.5 * box[1] - std::fabs(p.y[a]),
                                0.5 * box[2] - std::fabs(p.z[a])});
    if (fd < g.centre_margin_m) continue;
    for (std::size_t c = 0; c < p.size(); ++c) {
      if (c == a) continue;
      const double r = norm(p.pos(c) - p.pos(a));
      if (r < g.r_max_m) ++brute[static_cast<std::size_t>(r / g.bin_m)];
    }
  }
  EXPECT_EQ(g.pairs, brute);
  // n, from the neighbours within r_max, is the gas's density; g is flat: the outer half of r,
  // where each bin holds thousands of pairs, averages to 1.
  EXPECT_NEAR(g.number_density_m3 * box[0] * box[1] * box[2] / 6000.0, 1.0, 0.03);
  double sum = 0;
  int nbin = 0;
  for (std::size_t k = g.g.size() / 2; k < g.g.size(); ++k) sum += g.g[k], ++nbin;
  EXPECT_NEAR(sum / nbin, 1.0, 0.03);
  EXPECT_NEAR(g.g.back(), 1.0, 0.1);
  EXPECT_EQ(st.n_bonds, 0);
  EXPECT_EQ(st.cn_overall, 0.0);
}

TEST(StructureRdf, centres_a_clearance_inside_the_guard_zone_see_no_deficit_at_the_walls) {
  // An ideal gas whose centres keep their radius r = 10 um from the walls, as in a packing, in a
  // slab 70 um high. g up to r_max = d = 20 um, inner margin 0.5 d. With the clearance d / 2 the
  // centres lie within 5 um of the mid-plane and every shell stays where centres can be: g is
  // flat. Without it, centres up to 15 um from the mid-plane miss up to a quarter of the
  // outermost shell, the part within r of a wall: 8 % on average. The outermost bin is compared
  // with the bins at 5-10 um, which no centre's shell takes out of the slab either way (the
  // normalisation n, from the counts, would hide part of the deficit).
  const double r = 10e-6;
  const std::array<double, 3> box{1000e-6, 1000e-6, 70e-6};
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  Particles p;
  for (int k = 0; k < 50000; ++k)
    p.add(k, {u(rng) * (box[0] - 2 * r), u(rng) * (box[1] - 2 * r), u(rng) * (box[2] - 2 * r)}, r,
          r, 1.0);
  StructureParams prm;
  prm.inner_margin_d50 = 0.5;
  prm.rdf_max_d50 = 1.0;
  prm.rdf_bin_d50 = 0.05;
  auto outer_over_mid = [](const Rdf& g) {
    double mid = 0;
    for (std::size_t k = 5; k < 10; ++k) mid += g.g[k] / 5;
    return g.g.back() / mid;
  };
  const Rdf with = structure(p, Bonds{}, box, prm).rdf;
  EXPECT_NEAR(with.centre_margin_m, 30e-6, 1e-15);
  ASSERT_GT(with.n_centres, 1000);
  EXPECT_NEAR(with.g.back(), 1.0, 0.02);
  EXPECT_NEAR(outer_over_mid(with), 1.0, 0.02);
  prm.rdf_clearance_d50 = 0;
  const Rdf without = structure(p, Bonds{}, box, prm).rdf;
  EXPECT_NEAR(without.centre_margin_m, 20e-6, 1e-15);
  EXPECT_NEAR(outer_over_mid(without), 0.92, 0.02);
}

TEST(StructureEigen, symmetric_eigen_solves_a_rotated_fabric_and_a_random_matrix) {
  // Three bonds along n1 = (cos 30, sin 30, 0) and one along z: F = 3/4 n1 n1 + 1/4 e_z e_z.
  const double c = std::cos(kPi / 6), s = std::sin(kPi / 6);
  const std::array<std::array<double, 3>, 3> F = {
      {{0.75 * c * c, 0.75 * c * s, 0}, {0.75 * c * s, 0.75 * s * s, 0}, {0, 0, 0.25}}};
  const SymEigen3 e = symmetric_eigen(F);
  EXPECT_NEAR(e.values[0], 0.75, 1e-15);
  EXPECT_NEAR(e.values[1], 0.25, 1e-15);
  EXPECT_NEAR(e.values[2], 0.0, 1e-15);
  EXPECT_NEAR(e.vectors[0][0], c, 1e-15);
  EXPECT_NEAR(e.vectors[0][1], s, 1e-15);
  EXPECT_NEAR(e.vectors[1][2], 1.0, 1e-15);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    std::array<std::array<double, 3>, 3> a{};
    for (int i = 0; i < 3; ++i)
      for (int j = i; j < 3; ++j) a[i][j] = a[j][i] = u(rng);
    const SymEigen3 r = symmetric_eigen(a);
    EXPECT_GE(r.values[0], r.values[1]);
    EXPECT_GE(r.values[1], r.values[2]);
    for (int k = 0; k < 3; ++k)
      for (int i = 0; i < 3; ++i) {
        double av = 0;
        for (int j = 0; j < 3; ++j) av += a[i][j] * r.vectors[k][j];
        EXPECT_NEAR(av, r.values[k] * r.vectors[k][i], 1e-13);
        double dot = 0;
        for (int j = 0; j < 3; ++j) dot += r.vectors[k][j] * r.vectors[i][j];
        EXPECT_NEAR(dot, k == i ? 1.0 : 0.0, 1e-13);
      }
  }
}

}  // namespace
}  // namespace flexdem
