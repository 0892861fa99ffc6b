#pragma once
// FIRE: the Fast Inertial Relaxation Engine, a damped-dynamics energy minimiser.
//   E. Bitzek, P. Koskinen, F. Gähler, M. Moseler, P. Gumbsch, "Structural relaxation made
//   simple", Phys. Rev. Lett. 97 (2006) 170201. Parameters are the paper's recommended ones.
// It drives an Engine: after each velocity-Verlet step the velocities are mixed towards the force
// direction, v <- (1 - alpha) v + alpha |v| F/|F|; while the power P = F.v stays positive the time
// step grows and alpha shrinks, and as soon as P <= 0 the velocities are zeroed and the step is
// halved. Used for specimen generation only (statics: masses then only set the time scale); it
// lives beside the compaction it serves, above step/ whose Engine it drives (scripts/check-layers).
#include <cstdint>

#include "core/model.hpp"
#include "core/state.hpp"
#include "step/engine.hpp"

namespace flexdem {

struct FireParams {
  double dt_max_factor = 10.0;  // dt_max = factor * the initial dt
  double f_inc = 1.1, f_dec = 0.5, alpha_start = 0.1, f_alpha = 0.99;
  int n_min = 5;
  // Largest move per iteration as a fraction of the particle radius; faster particles are slowed
  // to it (as in common FIRE implementations' "maxmove"), which keeps FIRE's growing step and
  // velocity mixing from throwing a particle through its neighbours.
  double max_move_frac = 0.01;
};

/// Everything FIRE carries from one iteration to the next (a checkpoint holds it).
struct FireState {
  double dt_s = 0, dt0_s = 0, alpha = 0;
  std::int64_t n_pos = 0, iterations = 0;
};

class Fire {
 public:
  /// `model` must be the Model the engine was built on; Fire changes only its dt between steps.
  /// It turns on the engine's power sums (Engine::enable_power_sums), which iterate() reads.
  Fire(Model& model, Engine& engine, double dt0, FireParams params = {});
  /// One FIRE iteration (one engine step plus the velocity mixing). Returns max |F| [N] over free
  /// particles after the step.
  double iterate();
  /// Resets velocities to zero and dt/alpha to their starting values (after an external change of
  /// the configuration, e.g. an affine compression).
  void restart();
  double dt() const { return model_.dt_s; }
  FireState save() const { return {model_.dt_s, dt0_, alpha_, n_pos_, iterations_}; }
  /// Continues exactly where save() left off (sets the model's dt).
  void restore(const FireState& f);
  std::int64_t iterations() const { return iterations_; }

 private:
  Model& model_;
  Engine& engine_;
  double dt0_;
  FireParams prm_;
  double alpha_;
  std::int64_t n_pos_ = 0;
  std::int64_t iterations_ = 0;
};

}  // namespace flexdem
