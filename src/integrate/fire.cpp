#include "integrate/fire.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "core/blocks.hpp"
#include "core/parallel.hpp"
#include "core/reduce.hpp"

namespace flexdem {

Fire::Fire(Model& model, Engine& engine, double dt0, FireParams params)
    : model_(model), engine_(engine), dt0_(dt0), prm_(params), alpha_(params.alpha_start) {
  model_.dt_s = dt0_;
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
  // Power, |v|^2, |F|^2 and max |F|^2 over free particles (translation only: generation is
  // frictionless, so torques vanish), in one pass: the sums as deterministic_sum forms them
  // (each block in index order, the blocks in order), the maximum per block. The per-particle
  // loops run over the thread team: each touches only its own particle, and a maximum does not
  // depend on the order, so the bits are those of one thread.
  const std::size_t nb = (n + kReduceBlock - 1) / kReduceBlock;
  std::vector<std::array<double, 4>> partial(nb);
  parallel::for_each_block(nb, [&](std::size_t b) {
    std::array<double, 3> acc{};
    double m = 0;
    for (std::size_t a = b * kReduceBlock, e = std::min(n, (b + 1) * kReduceBlock); a < e; ++a) {
      if (p.motion[a] != Motion::free) continue;
      const double f2 = p.fx[a] * p.fx[a] + p.fy[a] * p.fy[a] + p.fz[a] * p.fz[a];
      acc[0] += p.fx[a] * p.vx[a] + p.fy[a] * p.vy[a] + p.fz[a] * p.vz[a];
      acc[1] += p.vx[a] * p.vx[a] + p.vy[a] * p.vy[a] + p.vz[a] * p.vz[a];
      acc[2] += f2;
      m = std::max(m, f2);
    }
    partial[b] = {acc[0], acc[1], acc[2], m};
  });
  std::array<double, 3> r{};
  double fmax2 = 0;
  for (const auto& q : partial) {
    for (std::size_t k = 0; k < 3; ++k) r[k] += q[k];
    fmax2 = std::max(fmax2, q[3]);
  }
  const double P = r[0], vnorm = std::sqrt(r[1]), fnorm = std::sqrt(r[2]);
  if (P > 0) {
    const bool mix_in = fnorm > 0;
    const double mix = mix_in ? alpha_ * vnorm / fnorm : 0.0, keep = 1 - alpha_;
    const double dt_next = ++n_pos_ > prm_.n_min
                               ? std::min(model_.dt_s * prm_.f_inc, prm_.dt_max_factor * dt0_)
                               : model_.dt_s;
    for_blocks(n, [&](std::size_t a0, std::size_t a1) {
      for (std::size_t a = a0; a < a1; ++a) {
        if (mix_in && p.motion[a] == Motion::free) {
          p.vx[a] = keep * p.vx[a] + mix * p.fx[a];
          p.vy[a] = keep * p.vy[a] + mix * p.fy[a];
          p.vz[a] = keep * p.vz[a] + mix * p.fz[a];
        }
        const double v2 = p.vx[a] * p.vx[a] + p.vy[a] * p.vy[a] + p.vz[a] * p.vz[a];
        const double vmax = prm_.max_move_frac * p.radius[a] / dt_next;
        if (v2 > vmax * vmax) {
          const double f = vmax / std::sqrt(v2);
          p.vx[a] *= f, p.vy[a] *= f, p.vz[a] *= f;
        }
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
