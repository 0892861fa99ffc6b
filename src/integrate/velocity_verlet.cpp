#include "integrate/velocity_verlet.hpp"

#include <cmath>

namespace flexdem {

DriftReport integrate_first_half(const Model& m, State& s) {
  Particles& p = s.particles;
  const std::size_t n = p.size();
  const double dt = m.dt_s, h = 0.5 * m.dt_s;
  double worst = 0;
#pragma omp parallel for schedule(static) reduction(max : worst)
  for (std::size_t a = 0; a < n; ++a) {
    if (p.motion[a] == Motion::free) {
      p.vx[a] += p.fx[a] * p.inv_mass[a] * h;
      p.vy[a] += p.fy[a] * p.inv_mass[a] * h;
      p.vz[a] += p.fz[a] * p.inv_mass[a] * h;
      p.wx[a] += p.tx[a] * p.inv_inertia[a] * h;
      p.wy[a] += p.ty[a] * p.inv_inertia[a] * h;
      p.wz[a] += p.tz[a] * p.inv_inertia[a] * h;
    }
    const double dx = p.vx[a] * dt, dy = p.vy[a] * dt, dz = p.vz[a] * dt;
    p.x[a] += dx, p.y[a] += dy, p.z[a] += dz;
    const double frac2 = (dx * dx + dy * dy + dz * dz) / (p.radius[a] * p.radius[a]);
    worst = std::max(worst, frac2);
    // q' = q + dt/2 (0, w) * q, renormalised: second-order accurate; orientation feeds no law.
    const double ax = 0.5 * dt * p.wx[a], ay = 0.5 * dt * p.wy[a], az = 0.5 * dt * p.wz[a];
    const double w = p.qw[a], x = p.qx[a], y = p.qy[a], z = p.qz[a];
    double nw = w - ax * x - ay * y - az * z;
    double nx = x + ax * w + ay * z - az * y;
    double ny = y - ax * z + ay * w + az * x;
    double nz = z + ax * y - ay * x + az * w;
    const double inv = 1.0 / std::sqrt(nw * nw + nx * nx + ny * ny + nz * nz);
    p.qw[a] = nw * inv, p.qx[a] = nx * inv, p.qy[a] = ny * inv, p.qz[a] = nz * inv;
  }
  DriftReport r;
  r.max_frac = std::sqrt(worst);
  if (r.max_frac > m.max_step_displacement_frac) {  // find the particle (rare path)
    for (std::size_t a = 0; a < n; ++a) {
      const double d = std::sqrt(p.vx[a] * p.vx[a] + p.vy[a] * p.vy[a] + p.vz[a] * p.vz[a]) * dt /
                       p.radius[a];
      if (d >= r.max_frac * (1 - 1e-12)) {
        r.particle = a;
        break;
      }
    }
  }
  return r;
}

void integrate_second_half(const Model& m, State& s) {
  Particles& p = s.particles;
  const std::size_t n = p.size();
  const double h = 0.5 * m.dt_s;
#pragma omp parallel for schedule(static)
  for (std::size_t a = 0; a < n; ++a) {
    if (p.motion[a] != Motion::free) continue;
    p.vx[a] += p.fx[a] * p.inv_mass[a] * h;
    p.vy[a] += p.fy[a] * p.inv_mass[a] * h;
    p.vz[a] += p.fz[a] * p.inv_mass[a] * h;
    p.wx[a] += p.tx[a] * p.inv_inertia[a] * h;
    p.wy[a] += p.ty[a] * p.inv_inertia[a] * h;
    p.wz[a] += p.tz[a] * p.inv_inertia[a] * h;
  }
}

void move_bodies(const Model& m, State& s) {
  for (auto& b : s.bodies) b.position += b.velocity * m.dt_s;
}

}  // namespace flexdem
