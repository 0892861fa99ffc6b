#pragma once
// Virtual 3- and 4-point bending test (spec §5). Rigid cylindrical supports of radius r_load with
// their axis along y: lower ones at x = +-L/2 under the beam, upper ones at x = +-(L/2 - a) on top
// (a = L/2: one upper support at x = 0, 3-point bending). The supports start a small gap away
// from the beam and approach it; each stops when it first carries force. Then the lower supports
// stay fixed while the upper ones move down at v_load until the displacement dz_max.
//
// Rigid-body drift: frictionless supports hold the beam neither in x and y nor against a rotation
// about z (yaw, which is even unstable under a prescribed deflection). After every step the
// mass-weighted mean x and y velocity of the particles and the rigid yaw rate are removed: a rigid
// velocity field, which changes no distance and exerts no force that could stiffen the beam.
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"
#include "step/engine.hpp"

namespace flexdem::quasi_static {
struct StaticPoint;
}

namespace flexdem::bending {

struct Spec {
  double span_m = 3.6e-3;           // L, distance of the lower supports
  double a_m = 1.8e-3;              // lower to neighbouring upper support; L/2 = 3-point
  double r_load_m = 100e-6;         // support radius
  double v_load_m_s = 10e-3;        // loading speed of the upper support(s)
  double v_approach_m_s = 10e-3;    // speed of the supports before they touch
  double approach_gap_m = 10e-9;    // starting gap between each support and the beam
  double dz_max_m = 5e-6;           // final displacement of the upper support(s)
  double ramp = 0;                  // fraction of dz_max over which the loading speed rises
                                    // smoothly (half cosine) from 0 to v_load; 0: a step
  bool remove_drift = true;
  double support_length_m = 0;      // 0: 1.5 x the beam's extent in y
  bool three_point() const { return a_m >= 0.5 * span_m * (1 - 1e-12); }
};

/// One record of the loading curve.
struct Record {
  std::int64_t step;
  double time_s;
  double dz_m;                      // displacement of the upper support(s) since loading began
  std::vector<double> support_fz_N; // z-force of the particles on each support (lower..., upper...)
  double f_upper_N;                 // total (positive) force on the upper support(s), F_tot
  double kinetic_J, elastic_J;
  // A static run's equilibrium: where on the path it is (break events, branch); null otherwise.
  const quasi_static::StaticPoint* point = nullptr;
};

/// Adds the supports to the model and state (names lower_left, lower_right, upper or
/// upper_left/upper_right), placed `approach_gap` from the beam's particles. Call before the
/// Engine is built. Returns the supports' length along y.
double add_supports(const Spec& spec, Model& m, State& s);

/// Adds only the supports' shapes to the model (a run resumed from a checkpoint, whose State
/// already holds the supports), with the length add_supports returned.
void add_support_shapes(const Spec& spec, Model& m, double length_m);

/// Where a bending run stands; with the engine State it is all a resumed run needs.
struct Progress {
  enum Phase : std::int64_t { approach = 0, loading = 1, done = 2 };
  std::int64_t phase = approach;
  std::int64_t approach_steps = 0;  // steps taken during the approach
  std::int64_t load_steps = 0;      // loading steps taken
  std::vector<double> z0;           // z of every support at the start of loading [m]
};

/// Runs approach and loading from `progress` (fresh: default-constructed). `record` is called at
/// the start of loading, after every `record_every` loading steps and at the end. `after_step`
/// (if set) is called after every step with the progress so far; when it returns false the run
/// stops there (interruption, checkpoint-and-stop) with `progress` telling where. `finished`
/// (if set) is asked after every loading step whether the test is over before dz_max (a beam
/// broken through); when it says so, that step is recorded and the run ends as at dz_max.
void run(const Spec& spec, Model& m, State& s, Engine& e, std::int64_t record_every,
         const std::function<void(const Record&)>& record, Progress& progress,
         const std::function<bool(const Progress&)>& after_step = {},
         const std::function<bool()>& finished = {});

/// A fresh run without interruption.
inline void run(const Spec& spec, Model& m, State& s, Engine& e, std::int64_t record_every,
                const std::function<void(const Record&)>& record) {
  Progress p;
  run(spec, m, s, e, record_every, record, p);
}

/// Loading steps of the whole test: the ramp (if any) plus the rest at full speed.
std::int64_t loading_steps(const Spec& spec, double dt_s);

/// Euler–Bernoulli modulus from the slope dF/dz (spec §5): 3-point E = L^3 k / (48 I),
/// 4-point E = L a^2 k / (4 I) (1 - 4a/(3L)), I = w h^3 / 12.
double modulus_from_slope(const Spec& spec, double slope_N_m, double w_m, double h_m);

/// Total z-force on the upper support(s) [N]: the bodies after the two lower ones, as
/// add_supports places them.
double upper_force_N(const State& s);
/// Displacement of the upper support(s) since loading began [m]; 0 before.
double upper_dz_m(const Progress& pr, const State& s);

/// Flexural stress [Pa] at total upper force F [N] as materials testers report it: 3-point
/// 3 F L / (2 w h^2), 4-point (loads at a from the supports) 3 F a / (w h^2); at the peak force it
/// is the flexural strength (spec §8).
double flexural_stress(const Spec& spec, double F_N, double w_m, double h_m);
/// Outer-fibre strain at the load-point deflection dz: 3-point 6 h dz / L^2, 4-point
/// 12 h dz / (a (3 L - 4 a)).
double flexural_strain(const Spec& spec, double dz_m, double h_m);

}  // namespace flexdem::bending
