#pragma once
// Structure figures of a bonded specimen (issue "Structure figures"): coordination numbers of the
// bulk and of the layer at the walls, packing density profiles across the beam's width and
// height, the radial distribution function of the bulk, the surface gaps of the bonded pairs and
// the bond fabric tensor. Inputs are the particles, the bonds and the nominal box (spec §4.3: the
// final box of the compaction, a cuboid [L, w, h] centred at the origin, summary.json's box_m).
// Lengths in m unless a name says "_d50" (in units of the mass median diameter d50,3, computed
// from the physical radii as specimen::mass_quantile does). Only intact bonds count.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/bonds.hpp"
#include "core/particles.hpp"

namespace flexdem {

struct StructureParams {
  // Inner region: particles whose centre is at least this far from every face of the nominal
  // box. The walls order the packing into layers (spec §4.4: the layers at the walls are
  // looser); on the reference specimen the centres of the first layer lie 0.3-0.7 d50,3 from
  // the wall and those of the second 1.0-1.6 d50,3 (most at 1.3), so 1.5 d50,3 leaves out the
  // first layer and most of the second.
  double inner_margin_d50 = 1.5;
  double slab_d50 = 0.25;     // slab thickness of the density profiles (rounded to tile the box)
  double rdf_bin_d50 = 0.02;  // bin width of g(r) (rounded so that the bins end at rdf_max)
  double rdf_max_d50 = 3.0;   // largest r of g(r)
  double rdf_clearance_d50 = 0.5;  // g(r) centres lie at least r_max + this from every face
  double gap_min_m = 0;       // gap histogram range [gap_min, gap_max]; below: underflow
  double gap_max_m = 12e-6;   // (twice the reference shell, the largest gap a bond is made at)
  double gap_bin_m = 0.5e-6;  // bin width (rounded so that the bins tile the range)
};

/// Solid fraction in slabs across one axis of the box.
struct DensityProfile {
  int axis = 1;                     // 0 = x, 1 = y, 2 = z
  double slab_m = 0;                // slab thickness: the box side / number of slabs
  std::vector<double> centre_m;     // slab centres [n_slabs]
  std::vector<double> solid_fraction;  // [n_slabs]
};

/// Radial distribution function g(r) of the bulk.
struct Rdf {
  double bin_m = 0, r_max_m = 0;
  double centre_margin_m = 0;       // centres lie at least this far from every face
  std::int64_t n_centres = 0;
  double number_density_m3 = 0;     // n: neighbours within r_max per centre / (4/3 pi r_max^3)
  std::vector<double> r_m;          // bin centres [n_bins]
  std::vector<double> g;            // [n_bins]; all 0 when there is no centre
  std::vector<std::int64_t> pairs;  // neighbours counted per bin (each centre's own count)
};

/// Histogram of the surface gaps g = |x_j - x_i| - r_i - r_j of bonded pairs (spec §3).
struct GapHistogram {
  std::vector<double> edges_m;         // [n_bins + 1]
  std::vector<std::int64_t> counts;    // [n_bins]; the last bin is closed, the others half-open
  std::int64_t underflow = 0;          // gaps < edges_m.front() (with gap_min = 0: physical
                                       // overlaps)
  std::int64_t overflow = 0;           // gaps > edges_m.back()
  std::int64_t overlapping = 0;        // gaps < 0: the physical spheres overlap
  double mean_m = 0, min_m = 0, max_m = 0;
  double q10_m = 0, q50_m = 0, q90_m = 0;  // number quantiles, convention of
                                           // specimen::number_quantile
};

/// Eigen decomposition of a symmetric 3 x 3 matrix: eigenvalues sorted descending, vectors[k] the
/// unit eigenvector of values[k], its largest-magnitude component made positive.
struct SymEigen3 {
  std::array<double, 3> values{};
  std::array<std::array<double, 3>, 3> vectors{};
};

struct Structure {
  double d50_3_m = 0;
  std::array<double, 3> box_m{};
  double inner_margin_m = 0;
  std::int64_t n_particles = 0, n_inner = 0, n_surface = 0, n_bonds = 0;
  // Coordination number: bonds per particle counting each bond at both ends (2 n_bonds / N
  // overall); a region's value is the mean over its particles, bonds to particles outside it
  // included.
  double cn_overall = 0, cn_inner = 0, cn_surface = 0;
  DensityProfile profile_y, profile_z;
  Rdf rdf;
  GapHistogram gaps;
  // Fabric tensor F = <n (x) n> over the bonds (n the unit vector between the centres); its trace
  // is 1, and 1/3 I means an isotropic bond network.
  std::array<std::array<double, 3>, 3> fabric{};
  SymEigen3 fabric_eigen;
};

/// Every figure above. Throws std::invalid_argument for no particles or a box side that is not
/// positive.
Structure structure(const Particles& p, const Bonds& b, const std::array<double, 3>& box_m,
                    const StructureParams& params = {});

/// Solid fraction per slab across `axis`: slabs of thickness close to slab_m tiling
/// [-box/2, box/2]; each sphere adds the exact volume between a slab's two planes (spherical
/// segments), divided by the slab volume.
DensityProfile density_profile(const Particles& p, const std::array<double, 3>& box_m, int axis,
                               double slab_m);

/// Jacobi rotations until the off-diagonal part is zero to rounding.
SymEigen3 symmetric_eigen(const std::array<std::array<double, 3>, 3>& a);

/// structure.json: every array of `s` (docs/generator.md, "structure.json").
std::string structure_json(const Structure& s);

/// Human-readable lines for `flexdem info`, each starting with `indent`.
std::string structure_text(const Structure& s, const std::string& indent);

}  // namespace flexdem
