#pragma once
// Particle–body contacts (spec §2 "Particle–support contact"): Hertz normal force with the
// equivalent radius R_e = sqrt(R' R''), R' = (1/r + 1/R)^-1 across the axis, R'' = r along it;
// a plane uses R_e = r. Bodies act on physical radii. Frictionless (supports are ideal rollers).
#include <algorithm>
#include <cmath>

#include "core/model.hpp"
#include "core/state.hpp"

namespace flexdem {

/// Adds body contact forces to the particle forces and records each body's total force and torque
/// (about its position) in s.bodies. Returns {energy dissipated, work done by bodies} in this step
/// [J], both deterministic.
struct BodyStepEnergy {
  double dissipated = 0;
  double work = 0;
};
BodyStepEnergy body_contacts(const Model& m, State& s);

/// The radii the bodies act on: the contact radii while a generation's walls use them
/// (Model::bodies_on_contact_radius with contact radii on), the physical radii otherwise.
inline const avec<double>& body_contact_radii(const Model& m, const State& s) {
  return m.bodies_on_contact_radius && s.use_contact_radius ? s.particles.contact_radius
                                                            : s.particles.radius;
}

/// Overlap dn [m], unit normal n (from the body towards the particle) and equivalent radius Re [m]
/// of a sphere of radius r at (x, y, z) against a body; false when they do not touch. With
/// margin > 0 [m], also true for a sphere within margin of touching (then dn is minus the gap).
/// Inline: it runs for every particle and body at every step (a generation's six walls), where
/// the call was 14 % of a step's time.
inline bool body_geometry(const BodyShape& sh, const BodyState& bs, double x, double y, double z,
                          double r, double& dn, Vec3& n, double& Re, double margin = 0.0) {
  if (sh.kind == BodyKind::cylinder) {
    const double dy = y - bs.position.y;
    if (std::fabs(dy) > 0.5 * sh.length_m) return false;
    const double dx = x - bs.position.x, dz = z - bs.position.z;
    const double d2 = dx * dx + dz * dz, reach = r + sh.radius_m, within = reach + margin;
    if (d2 >= within * within) return false;
    const double d = std::sqrt(d2);
    dn = reach - d;
    n = Vec3{dx / d, 0.0, dz / d};
    const double Rp = 1.0 / (1.0 / r + 1.0 / sh.radius_m);
    Re = std::sqrt(Rp * r);
    return true;
  }
  const double dist = (x - bs.position.x) * sh.normal.x + (y - bs.position.y) * sh.normal.y +
                      (z - bs.position.z) * sh.normal.z;
  if (dist >= r + margin) return false;
  dn = r - dist;
  n = sh.normal;
  Re = r;
  return true;
}

/// False only when no sphere of radius at most r_max [m] with its centre in the box lo..hi [m]
/// can touch the body, within margin [m]: a conservative test for a group of particles, which
/// then need no body_geometry. The bound is widened by a relative 1e-9 of the lengths involved,
/// far above the rounding of body_geometry's own distance, so the test never skips a particle
/// that body_geometry would find touching.
inline bool body_may_touch_box(const BodyShape& sh, const BodyState& bs, const double (&lo)[3],
                               const double (&hi)[3], double r_max, double margin = 0.0) {
  const double P[3] = {bs.position.x, bs.position.y, bs.position.z};
  double scale = r_max + std::fabs(margin);
  for (int c = 0; c < 3; ++c)
    scale += std::fabs(lo[c]) + std::fabs(hi[c]) + std::fabs(P[c]);
  const double slack = 1e-9 * scale;
  if (sh.kind == BodyKind::cylinder) {
    // Axis along y through (P_x, P_z), of length length_m.
    if (lo[1] - P[1] > 0.5 * sh.length_m + slack || P[1] - hi[1] > 0.5 * sh.length_m + slack)
      return false;
    const double dx = std::max({lo[0] - P[0], 0.0, P[0] - hi[0]});
    const double dz = std::max({lo[2] - P[2], 0.0, P[2] - hi[2]});
    const double within = r_max + sh.radius_m + margin + slack;
    return dx * dx + dz * dz < within * within;
  }
  const double nrm[3] = {sh.normal.x, sh.normal.y, sh.normal.z};
  double dmin = 0;  // the smallest signed distance of a centre in the box from the plane
  for (int c = 0; c < 3; ++c) dmin += (nrm[c] > 0 ? lo[c] - P[c] : hi[c] - P[c]) * nrm[c];
  return dmin < r_max + margin + slack;
}

/// Overlap [m] of a sphere of radius r at (x, y, z) with a body; 0 when they do not touch.
double body_overlap(const BodyShape& sh, const BodyState& bs, double x, double y, double z,
                    double r);

/// Elastic energy stored in particle–body contacts [J] (deterministic); with `owned`, that of the
/// particles with owned[a] != 0 only.
double body_elastic_energy(const Model& m, const State& s,
                           const std::vector<std::uint8_t>* owned = nullptr);

}  // namespace flexdem
