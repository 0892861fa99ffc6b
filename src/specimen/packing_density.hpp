#pragma once
// Bulk packing density by the nested-cuboid method (spec §4.4): cuboids of several sizes centred
// in the specimen; for each, the volumes of the particles whose CENTRES lie inside are summed and
// divided by the cuboid volume; the bulk value is the average over the cuboids. Counting whole
// particles by their centres makes each cuboid's value noisy by the particles that straddle its
// faces, which is why several sizes are averaged. All lengths in m.
#include <array>
#include <vector>

#include "core/particles.hpp"
#include "core/vec3.hpp"

namespace flexdem::specimen {

struct PackingDensity {
  std::vector<std::array<double, 3>> cuboids_m;  // sizes used (Lx, Ly, Lz)
  std::vector<double> density;  // per cuboid: sum of volumes of particles whose CENTRES lie
                                // inside / cuboid volume
  double mean = 0;              // average over the cuboids
};

/// Each cuboid is axis-aligned and centred at `centre`; a particle belongs to it when its centre
/// lies in the half-open box [c - L/2, c + L/2) on every axis (so cuboids that tile space count
/// every particle once). Particle volumes use the physical radius, 4/3 pi r^3. Throws
/// std::invalid_argument when `sizes` is empty or a side is not positive and finite.
PackingDensity nested_cuboid_density(const Particles& p, const Vec3& centre,
                                     const std::vector<std::array<double, 3>>& sizes);

/// Default cuboid sizes for a specimen box of sides box_m (centre the cuboids in the box): five
/// cuboids with side_k = f * (box_k - 2 * margin), f in {0.6, 0.7, 0.8, 0.9, 1.0}, and
/// margin = 2 * d50.
///
/// Why: the layers next to the walls are looser (no centre lies closer than r to a wall, and the
/// first layer is ordered), and the spec's bulk value (about 63 %) excludes them. Centre density
/// oscillates with a period of about one diameter for the first few layers, so the margin keeps
/// every face at least two diameters from the walls, beyond the first two layers. The reference
/// beam (256 x 235 µm section, d50 = 31 µm) is only about 8 diameters high, so the cuboids cannot
/// be small: a cuboid about two diameters high holds only a few hundred particles and its
/// value is noisy by several percent from particles straddling its faces. Hence the largest
/// cuboid uses all of the box inside the margin, and the smaller ones shrink by 10 % steps: in
/// the reference beam their faces sweep over 2.0 to 2.9 diameters from the top and bottom walls,
/// i.e. across most of one layer period, so the average does not depend on where the faces fall
/// relative to the layering. (Reference beam: cuboid heights 79 to 132 µm, about 500 to 2400
/// particles.) Throws std::invalid_argument when d50_m is not positive or a box side is not
/// larger than 4 * d50 (nothing would be left inside the margins).
std::vector<std::array<double, 3>> default_cuboids(const std::array<double, 3>& box_m,
                                                   double d50_m);

}  // namespace flexdem::specimen
