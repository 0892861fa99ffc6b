#include "specimen/fire.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "core/blocks.hpp"
#include "core/parallel.hpp"

namespace flexdem {

Fire::Fire(Model& model, Engine& engine, double dt0, FireParams params)
    : model_(model), engine_(engine), dt0_(dt0), prm_(params), alpha_(params.alpha_start) {
  model_.dt_s = dt0_;
  engine_.enable_power_sums(true);
}

void Fire::restore(const FireState& f) {
  model_.dt_s = f.dt_s;
  dt0_ = f.dt0_s;
  alpha_ = f.alpha;
  n_pos_ = f.n_pos;
  iterations_ = f.iterations;
}

void Fire::restart() {
  Particles& p = engine_.state().particles;
  for (std::size_t a = 0; a < p.size(); ++a) {
    p.vx[a] = p.vy[a] = p.vz[a] = 0.0;
    p.wx[a] = p.wy[a] = p.wz[a] = 0.0;
  }
  model_.dt_s = dt0_;
  alpha_ = prm_.alpha_start;
  n_pos_ = 0;
}

double Fire::iterate() {
  engine_.step();
  ++iterations_;
  Particles& p = engine_.state().particles;
  const std::size_t n = p.size();
  // Power, |v|^2, |F|^2 and max |F|^2 over free particles, made by the step's second half-kick
  // (integrate/power_sums.hpp; the constructor asked the engine for them).
  const PowerSums& ps = engine_.power_sums();
  const double fmax2 = ps.f2_max;
  const double P = ps.power, vnorm = std::sqrt(ps.v2), fnorm = std::sqrt(ps.f2);
  if (P > 0) {
    const bool mix_in = fnorm > 0;
    const double mix = mix_in ? alpha_ * vnorm / fnorm : 0.0, keep = 1 - alpha_;
    const double dt_next = ++n_pos_ > prm_.n_min
                               ? std::min(model_.dt_s * prm_.f_inc, prm_.dt_max_factor * dt0_)
                               : model_.dt_s;
    const double frac = prm_.max_move_frac;
    for_blocks(n, [&](std::size_t a0, std::size_t a1) {
      // A vector loop with the branches as selects: an unmixed or uncapped velocity is kept
      // as it is (times exactly 1), so the bits are those of the branches.
      double* __restrict vx = p.vx.data();
      double* __restrict vy = p.vy.data();
      double* __restrict vz = p.vz.data();
      const double* __restrict fx = p.fx.data();
      const double* __restrict fy = p.fy.data();
      const double* __restrict fz = p.fz.data();
      const double* __restrict rad = p.radius.data();
      const Motion* __restrict mo = p.motion.data();
      const double kp = keep, mx = mix, fr = frac, dtn = dt_next;  // (copies: not via the capture)
      alignas(64) double mixes[kWorkBlock];  // 1 where the particle's velocity is mixed
      for (std::size_t a = a0; a < a1; ++a)
        mixes[a - a0] = mix_in && mo[a] == Motion::free ? 1.0 : 0.0;
#pragma omp simd
      for (std::size_t a = a0; a < a1; ++a) {
        const double on = mixes[a - a0];
        const double ux = on != 0.0 ? kp * vx[a] + mx * fx[a] : vx[a];
        const double uy = on != 0.0 ? kp * vy[a] + mx * fy[a] : vy[a];
        const double uz = on != 0.0 ? kp * vz[a] + mx * fz[a] : vz[a];
        const double v2 = ux * ux + uy * uy + uz * uz;
        const double vmax = fr * rad[a] / dtn;
        const double f = v2 > vmax * vmax ? vmax / std::sqrt(v2) : 1.0;
        vx[a] = ux * f, vy[a] = uy * f, vz[a] = uz * f;
      }
    });
    if (n_pos_ > prm_.n_min) {
      model_.dt_s = std::min(model_.dt_s * prm_.f_inc, prm_.dt_max_factor * dt0_);
      alpha_ *= prm_.f_alpha;
    }
  } else {
    n_pos_ = 0;
    model_.dt_s *= prm_.f_dec;
    alpha_ = prm_.alpha_start;
    for_blocks(n, [&](std::size_t a0, std::size_t a1) {
      for (std::size_t a = a0; a < a1; ++a) {
        p.vx[a] = p.vy[a] = p.vz[a] = 0.0;
        p.wx[a] = p.wy[a] = p.wz[a] = 0.0;
      }
    });
  }
  return std::sqrt(fmax2);
}

}  // namespace flexdem
