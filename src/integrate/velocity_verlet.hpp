#pragma once
// Velocity Verlet for translation and rotation (spheres: isotropic inertia, so the rotational
// update needs no body-frame transform).
//   first half:  v += F/m dt/2,  w += T/I dt/2,  x += v dt,  q <- normalise(q + dt/2 (0,w) q)
//   second half: v += F/m dt/2,  w += T/I dt/2
// Particles with Motion::prescribed keep their velocities; their positions still advance.
#include "core/model.hpp"
#include "core/state.hpp"
#include "integrate/power_sums.hpp"

namespace flexdem {

/// Returns the largest |v| dt / r of the step (a blow-up indicator) and its particle index.
struct DriftReport {
  double max_frac = 0;
  std::size_t particle = 0;
  /// Largest squared displacement from the Verlet list's reference positions after the drift,
  /// max |x - ref|^2 [m^2] (verlet_needs_rebuild's own measure, to the bit), or -1 when the list
  /// has no reference for these particles. Measured here, where x is in cache anyway.
  double ref_d2_max = -1;
};
DriftReport integrate_first_half(const Model& m, State& s);
/// Returns false if some velocity, force or torque is not finite (the caller finds which). With
/// `sums`, also FIRE's sums of the new velocities and the forces (integrate/power_sums.hpp), to
/// the bits of power_sums.
bool integrate_second_half(const Model& m, State& s, PowerSums* sums = nullptr);
void move_bodies(const Model& m, State& s);

}  // namespace flexdem
