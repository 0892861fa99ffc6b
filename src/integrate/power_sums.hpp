#pragma once
// FIRE's sums over the free particles (specimen/fire.hpp): the power P = F.v, |v|^2 and |F|^2,
// and the largest |F|^2. Translations only: generation is frictionless, so torques vanish. Each
// block of kReduceBlock particles is summed in index order and the blocks are added in block
// order (core/reduce.hpp's order), so the bits are the same for any thread team. The second
// half-kick makes them while its block is in cache (integrate_second_half); power_sums is the
// same pass on its own.
#include <algorithm>
#include <array>
#include <cstddef>
#include <vector>

#include "core/particles.hpp"
#include "core/reduce.hpp"

namespace flexdem {

struct PowerSums {
  double power = 0;   // sum F.v [W]
  double v2 = 0;      // sum |v|^2 [m^2/s^2]
  double f2 = 0;      // sum |F|^2 [N^2]
  double f2_max = 0;  // max |F|^2 [N^2]
};

/// The sums (power, v2, f2) and the maximum of particles [a0, a1), at most kReduceBlock of them.
inline std::array<double, 4> power_sums_block(const Particles& p, std::size_t a0, std::size_t a1) {
  // Each particle's three terms first, in a vector loop (0 for a particle that is not free),
  // then their sums in index order. Adding +0 leaves a sum as it was (it is never -0: it starts
  // at +0, and round-to-nearest gives -0 only for two -0s), and max(m, 0) is m, so these are the
  // bits of skipping those particles. (The sums stay three serial chains: their order is what
  // the bits depend on.)
  alignas(64) double tp[kReduceBlock], tv[kReduceBlock], tf[kReduceBlock];
  const double* __restrict fx = p.fx.data();
  const double* __restrict fy = p.fy.data();
  const double* __restrict fz = p.fz.data();
  const double* __restrict vx = p.vx.data();
  const double* __restrict vy = p.vy.data();
  const double* __restrict vz = p.vz.data();
  const Motion* __restrict mo = p.motion.data();
  alignas(64) double free_[kReduceBlock];  // staged as doubles, as in the integrator
  for (std::size_t a = a0; a < a1; ++a) free_[a - a0] = mo[a] == Motion::free ? 1.0 : 0.0;
#pragma omp simd
  for (std::size_t a = a0; a < a1; ++a) {
    const bool on = free_[a - a0] != 0.0;
    const double f2 = fx[a] * fx[a] + fy[a] * fy[a] + fz[a] * fz[a];
    tp[a - a0] = on ? fx[a] * vx[a] + fy[a] * vy[a] + fz[a] * vz[a] : 0.0;
    tv[a - a0] = on ? vx[a] * vx[a] + vy[a] * vy[a] + vz[a] * vz[a] : 0.0;
    tf[a - a0] = on ? f2 : 0.0;
  }
  double s0 = 0, s1 = 0, s2 = 0, m = 0;
  for (std::size_t k = 0; k < a1 - a0; ++k) {
    s0 += tp[k], s1 += tv[k], s2 += tf[k];
    m = std::max(m, tf[k]);
  }
  return {s0, s1, s2, m};
}

/// The blocks' sums added in block order, the maxima combined.
inline PowerSums add_power_blocks(const std::vector<std::array<double, 4>>& partial) {
  PowerSums r;
  for (const auto& q : partial) {
    r.power += q[0], r.v2 += q[1], r.f2 += q[2];
    r.f2_max = std::max(r.f2_max, q[3]);
  }
  return r;
}

/// The whole pass over the thread team.
inline PowerSums power_sums(const Particles& p) {
  const std::size_t n = p.size(), nb = (n + kReduceBlock - 1) / kReduceBlock;
  std::vector<std::array<double, 4>> partial(nb);
  parallel::for_each_block(nb, [&](std::size_t b) {
    partial[b] = power_sums_block(p, b * kReduceBlock, std::min(n, (b + 1) * kReduceBlock));
  });
  return add_power_blocks(partial);
}

}  // namespace flexdem
