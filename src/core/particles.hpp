#pragma once
// Particle store: struct of arrays, every array has shape [n] in storage order. Storage order
// may differ from id order; persistent history elsewhere is keyed by `id`, never by index.
#include <array>
#include <cstdint>
#include <numbers>
#include <vector>

#include "core/aligned.hpp"
#include "core/vec3.hpp"

namespace flexdem {

/// Per-particle motion flag. A prescribed particle keeps the velocity and angular velocity it was
/// given (forces still act on it and are recorded as its reaction); used for loading lattices.
enum class Motion : std::uint8_t { free = 0, prescribed = 1 };

struct Particles {
  // ---- hot state, touched every step ----
  avec<double> x, y, z;        // centre [m]
  avec<double> vx, vy, vz;     // velocity [m/s]
  avec<double> wx, wy, wz;     // angular velocity [rad/s]
  avec<double> fx, fy, fz;     // total force of the current step [N]
  avec<double> tx, ty, tz;     // total torque of the current step [N m]
  avec<double> radius;         // physical radius r [m]
  avec<double> contact_radius; // r^c = r + shell [m] (spec §1); equals radius without a shell
  avec<double> inv_mass;       // 1/m [1/kg]
  avec<double> inv_inertia;    // 1/I [1/(kg m^2)], I = 2/5 m r^2
  // ---- orientation, integrated but read by no law yet ----
  avec<double> qw, qx, qy, qz; // unit quaternion
  // ---- cold bookkeeping ----
  std::vector<std::int64_t> id;        // stable particle id
  std::vector<std::uint16_t> material; // index into Model::materials
  std::vector<Motion> motion;

  std::size_t size() const { return id.size(); }
  void reserve(std::size_t n);
  /// Every per-particle array of doubles, in the order declared above: for code that copies
  /// particles whole (a distributed run's slabs, quasi_static/slab.hpp).
  static constexpr std::size_t n_double_arrays = 23;
  std::array<avec<double>*, n_double_arrays> double_arrays() {
    return {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz, &radius,
            &contact_radius, &inv_mass, &inv_inertia, &qw, &qx, &qy, &qz};
  }
  std::array<const avec<double>*, n_double_arrays> double_arrays() const {
    return {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz, &radius,
            &contact_radius, &inv_mass, &inv_inertia, &qw, &qx, &qy, &qz};
  }
  /// Appends a particle at rest with identity orientation. Mass and inertia follow from the
  /// density: m = rho 4/3 pi r^3, I = 2/5 m r^2 (spec §1).
  std::size_t add(std::int64_t pid, const Vec3& pos, double r, double r_contact, double density,
                  std::uint16_t mat = 0);
  double mass(std::size_t i) const { return 1.0 / inv_mass[i]; }
  double inertia(std::size_t i) const { return 1.0 / inv_inertia[i]; }
  Vec3 pos(std::size_t i) const { return {x[i], y[i], z[i]}; }
  Vec3 vel(std::size_t i) const { return {vx[i], vy[i], vz[i]}; }
  Vec3 omega(std::size_t i) const { return {wx[i], wy[i], wz[i]}; }
  Vec3 force(std::size_t i) const { return {fx[i], fy[i], fz[i]}; }
  Vec3 torque(std::size_t i) const { return {tx[i], ty[i], tz[i]}; }
  void set_pos(std::size_t i, const Vec3& p) { x[i] = p.x, y[i] = p.y, z[i] = p.z; }
  void set_vel(std::size_t i, const Vec3& v) { vx[i] = v.x, vy[i] = v.y, vz[i] = v.z; }
  void set_omega(std::size_t i, const Vec3& w) { wx[i] = w.x, wy[i] = w.y, wz[i] = w.z; }
  /// Storage index of each id; built on demand by callers that need it.
  std::vector<std::uint32_t> index_by_id_sorted() const;
};

}  // namespace flexdem
