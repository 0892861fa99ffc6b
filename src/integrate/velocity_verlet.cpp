#include "integrate/velocity_verlet.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "core/blocks.hpp"
#include "core/parallel.hpp"
#include "integrate/power_sums.hpp"
#include "neighbor/verlet_list.hpp"

namespace flexdem {

namespace {
/// True when every w and torque of particles [a0, a1) is zero: the sum of their magnitudes is
/// then +0, and it is not for any nonzero, Inf or NaN term (a sum of non-negative terms does not
/// round to 0), so such a block takes the full update and its finite check.
inline bool spin_free(const double* __restrict wx, const double* __restrict wy,
                      const double* __restrict wz, const double* __restrict tx,
                      const double* __restrict ty, const double* __restrict tz, std::size_t a0,
                      std::size_t a1) {
  double s = 0;
#pragma omp simd reduction(+ : s)
  for (std::size_t a = a0; a < a1; ++a)
    s += (std::fabs(wx[a]) + std::fabs(wy[a]) + std::fabs(wz[a])) +
         (std::fabs(tx[a]) + std::fabs(ty[a]) + std::fabs(tz[a]));
  return s == 0.0;
}
}  // namespace

DriftReport integrate_first_half(const Model& m, State& s) {
  Particles& p = s.particles;
  const std::size_t n = p.size();
  const double dt = m.dt_s, h = 0.5 * m.dt_s;
  const std::size_t nblk = (n + kWorkBlock - 1) / kWorkBlock;
  std::vector<double> worst(nblk, 0.0);  // per block: max (|v| dt / r)^2
  const Contacts& c = s.contacts;
  const bool have_ref = c.ref_x.size() == n && c.ref_y.size() == n && c.ref_z.size() == n;
  std::vector<double> ref_worst(have_ref ? nblk : 0, 0.0);  // per block: max |x - ref|^2
  for_blocks(n, [&](std::size_t a0, std::size_t a1) {
    // Restrict-qualified pointers declared here, in the loop's own scope: through the lambda's
    // captures GCC cannot prove the arrays distinct and leaves the loop scalar (both half steps
    // took 1.9 times as long, bench/README.md).
    double* __restrict x = p.x.data();
    double* __restrict y = p.y.data();
    double* __restrict z = p.z.data();
    double* __restrict vx = p.vx.data();
    double* __restrict vy = p.vy.data();
    double* __restrict vz = p.vz.data();
    double* __restrict wx = p.wx.data();
    double* __restrict wy = p.wy.data();
    double* __restrict wz = p.wz.data();
    double* __restrict qw = p.qw.data();
    double* __restrict qx = p.qx.data();
    double* __restrict qy = p.qy.data();
    double* __restrict qz = p.qz.data();
    const double* __restrict fx = p.fx.data();
    const double* __restrict fy = p.fy.data();
    const double* __restrict fz = p.fz.data();
    const double* __restrict tx = p.tx.data();
    const double* __restrict ty = p.ty.data();
    const double* __restrict tz = p.tz.data();
    const double* __restrict im = p.inv_mass.data();
    const double* __restrict ii = p.inv_inertia.data();
    const double* __restrict r = p.radius.data();
    const Motion* __restrict mo = p.motion.data();
    // Prescribed particles keep their velocities: the kick is multiplied by 0. The factors are
    // staged as doubles: a byte array in the loop below would make GCC vectorise it 64 particles
    // at a time (the vector width of bytes) and spill registers.
    alignas(64) double kicks[kWorkBlock];
    for (std::size_t a = a0; a < a1; ++a) kicks[a - a0] = mo[a] == Motion::free ? h : 0.0;
    double wmax = 0;
    if (spin_free(wx, wy, wz, tx, ty, tz, a0, a1)) {
      // No particle of the block spins or feels a torque (every block of a frictionless
      // generation): w stays 0 and q as it is, so only the translations are stepped, with the
      // same operations as below: 5 of the 22 arrays are not read and 7 of 13 not written. (The
      // full update would renormalise q: exact for the identity, which every generated
      // specimen has; otherwise q keeps bits a rounding could have moved.)
#pragma omp simd reduction(max : wmax)
      for (std::size_t a = a0; a < a1; ++a) {
        const double kick = kicks[a - a0];
        vx[a] += fx[a] * im[a] * kick, vy[a] += fy[a] * im[a] * kick, vz[a] += fz[a] * im[a] * kick;
        const double dx = vx[a] * dt, dy = vy[a] * dt, dz = vz[a] * dt;
        x[a] += dx, y[a] += dy, z[a] += dz;
        const double frac2 = (dx * dx + dy * dy + dz * dz) / (r[a] * r[a]);
        wmax = frac2 > wmax ? frac2 : wmax;
      }
    } else {
#pragma omp simd reduction(max : wmax)
      for (std::size_t a = a0; a < a1; ++a) {
        const double kick = kicks[a - a0];
        vx[a] += fx[a] * im[a] * kick, vy[a] += fy[a] * im[a] * kick, vz[a] += fz[a] * im[a] * kick;
        wx[a] += tx[a] * ii[a] * kick, wy[a] += ty[a] * ii[a] * kick, wz[a] += tz[a] * ii[a] * kick;
        const double dx = vx[a] * dt, dy = vy[a] * dt, dz = vz[a] * dt;
        x[a] += dx, y[a] += dy, z[a] += dz;
        const double frac2 = (dx * dx + dy * dy + dz * dz) / (r[a] * r[a]);
        wmax = frac2 > wmax ? frac2 : wmax;
        // q' = q + dt/2 (0, w) * q, renormalised: second-order accurate; orientation feeds no law.
        const double ax = 0.5 * dt * wx[a], ay = 0.5 * dt * wy[a], az = 0.5 * dt * wz[a];
        const double w0 = qw[a], x0 = qx[a], y0 = qy[a], z0 = qz[a];
        const double nw = w0 - ax * x0 - ay * y0 - az * z0;
        const double nx = x0 + ax * w0 + ay * z0 - az * y0;
        const double ny = y0 - ax * z0 + ay * w0 + az * x0;
        const double nz = z0 + ax * y0 - ay * x0 + az * w0;
        const double inv = 1.0 / std::sqrt(nw * nw + nx * nx + ny * ny + nz * nz);
        qw[a] = nw * inv, qx[a] = nx * inv, qy[a] = ny * inv, qz[a] = nz * inv;
      }
    }
    worst[a0 / kWorkBlock] = wmax;
    if (have_ref) {
      // The block's new positions are still in cache: verlet_needs_rebuild's pass, done here.
      const double dmax = max_sq_displacement(x, y, z, c.ref_x.data(), c.ref_y.data(),
                                              c.ref_z.data(), a0, a1);
      ref_worst[a0 / kWorkBlock] = dmax;
    }
  });
  DriftReport rep;
  if (have_ref) {
    rep.ref_d2_max = 0;
    for (double v : ref_worst) rep.ref_d2_max = std::max(rep.ref_d2_max, v);
  }
  double w2 = 0;
  for (double v : worst) w2 = std::max(w2, v);
  rep.max_frac = std::sqrt(w2);
  if (rep.max_frac > m.max_step_displacement_frac) {  // find the particle (rare path)
    for (std::size_t a = 0; a < n; ++a) {
      const double d =
          std::sqrt(p.vx[a] * p.vx[a] + p.vy[a] * p.vy[a] + p.vz[a] * p.vz[a]) * dt / p.radius[a];
      if (d >= rep.max_frac * (1 - 1e-12)) {
        rep.particle = a;
        break;
      }
    }
  }
  return rep;
}

namespace {
/// The second half-kick of particles [a0, a1) (one work block); returns the sum of their new
/// velocities, a finite check.
double second_kick(Particles& p, double h, std::size_t a0, std::size_t a1) {
  double* __restrict vx = p.vx.data();
  double* __restrict vy = p.vy.data();
  double* __restrict vz = p.vz.data();
  double* __restrict wx = p.wx.data();
  double* __restrict wy = p.wy.data();
  double* __restrict wz = p.wz.data();
  const double* __restrict fx = p.fx.data();
  const double* __restrict fy = p.fy.data();
  const double* __restrict fz = p.fz.data();
  const double* __restrict tx = p.tx.data();
  const double* __restrict ty = p.ty.data();
  const double* __restrict tz = p.tz.data();
  const double* __restrict im = p.inv_mass.data();
  const double* __restrict ii = p.inv_inertia.data();
  const Motion* __restrict mo = p.motion.data();
  // A NaN or Inf in any force or torque reaches the velocities now (NaN * 0 and Inf * 0 are NaN,
  // so prescribed particles too), and one in a velocity reaches this sum: the cheap finite
  // check of the step rides on the kick.
  alignas(64) double kicks[kWorkBlock];  // as in the first half
  for (std::size_t a = a0; a < a1; ++a) kicks[a - a0] = mo[a] == Motion::free ? h : 0.0;
  double acc = 0;
  if (spin_free(wx, wy, wz, tx, ty, tz, a0, a1)) {  // w stays 0 (as in the first half)
#pragma omp simd reduction(+ : acc)
    for (std::size_t a = a0; a < a1; ++a) {
      const double kick = kicks[a - a0];
      vx[a] += fx[a] * im[a] * kick, vy[a] += fy[a] * im[a] * kick, vz[a] += fz[a] * im[a] * kick;
      acc += vx[a] + vy[a] + vz[a];
    }
    return acc;
  }
#pragma omp simd reduction(+ : acc)
  for (std::size_t a = a0; a < a1; ++a) {
    const double kick = kicks[a - a0];
    vx[a] += fx[a] * im[a] * kick, vy[a] += fy[a] * im[a] * kick, vz[a] += fz[a] * im[a] * kick;
    wx[a] += tx[a] * ii[a] * kick, wy[a] += ty[a] * ii[a] * kick, wz[a] += tz[a] * ii[a] * kick;
    acc += (vx[a] + vy[a] + vz[a]) + (wx[a] + wy[a] + wz[a]);
  }
  return acc;
}
}  // namespace

bool integrate_second_half(const Model& m, State& s, PowerSums* sums) {
  Particles& p = s.particles;
  const double h = 0.5 * m.dt_s;
  const std::size_t n = p.size();
  const std::size_t nblk = (n + kWorkBlock - 1) / kWorkBlock;
  std::vector<double> probe(nblk, 0.0);
  if (sums == nullptr) {
    for_blocks(n, [&](std::size_t a0, std::size_t a1) {
      probe[a0 / kWorkBlock] = second_kick(p, h, a0, a1);
    });
  } else {
    // FIRE's sums made while each block of kReduceBlock particles is in cache: the same work
    // blocks kicked in turn (the same code path for every particle, so the same bits), then
    // the block's sums, in power_sums' order. Reading the forces and velocities again in a pass
    // of their own was 3 % of a 10^6 generation step.
    static_assert(kReduceBlock % kWorkBlock == 0);
    const std::size_t nr = (n + kReduceBlock - 1) / kReduceBlock;
    std::vector<std::array<double, 4>> partial(nr);
    parallel::for_each_block(nr, [&](std::size_t b) {
      const std::size_t b0 = b * kReduceBlock, b1 = std::min(n, b0 + kReduceBlock);
      for (std::size_t a0 = b0; a0 < b1; a0 += kWorkBlock)
        probe[a0 / kWorkBlock] = second_kick(p, h, a0, std::min(b1, a0 + kWorkBlock));
      partial[b] = power_sums_block(p, b0, b1);
    });
    *sums = add_power_blocks(partial);
  }
  for (double v : probe)
    if (!std::isfinite(v)) return false;
  return true;
}

void move_bodies(const Model& m, State& s) {
  for (auto& b : s.bodies) b.position += b.velocity * m.dt_s;
}

}  // namespace flexdem
