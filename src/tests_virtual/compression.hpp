#pragma once
// Virtual uniaxial compression (or tension) of a beam along x. The particles of the two end slabs
// (the grips, each `grip` thick) are held as prescribed particles: they keep the velocity they
// are given, +v on the left and -v on the right (compression; the reverse in tension), so each
// end moves by half the imposed shortening. The load is the reaction of the grips: the force
// the rest of the beam exerts on their particles. The strain is measured as an extensometer
// would, between two gauge sections inside the beam (the mean x of the free particles of a thin
// slab at each gauge mark), so the grips' end effects stay out of it:
//   sigma = (F_right - F_left) / 2 / (w h)   [Pa, compression positive],
//   eps   = -(d_R - d_L) / (X_R0 - X_L0),     d = mean x displacement of a gauge slab,
// and E is the slope of sigma over eps (spec §5's modulus by a direct test rather than beam
// theory). A simple-cubic lattice gives E = kn A / l (spec §6), like its bending test.
//
// The grips hold the end faces against lateral expansion (Poisson), as glued platens would; the
// gauge sections lie a grip length or more inside, where the state is uniaxial.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"
#include "step/engine.hpp"

namespace flexdem::compression {

struct Spec {
  double strain_max = 1e-3;     // nominal strain at the end: shortening / grip-to-grip length
  double v_load_m_s = 10e-3;    // speed of each grip
  double ramp = 0.1;            // fraction of strain_max over which the speed rises smoothly
                                // (half cosine) from 0 to v_load; 0: a step
  double grip_m = 0;            // thickness of each grip slab; 0: two mean particle diameters
  double gauge = 0.5;           // gauge length as a fraction of the beam's length, centred
  bool tension = false;         // pull instead of push
};

/// The particles a test holds and watches, chosen once by setup() on the undeformed beam (calling
/// setup again on a deformed beam would choose others and re-zero the gauges).
struct Layout {
  std::vector<std::uint32_t> left, right;            // grip particles (storage indices)
  std::vector<std::uint32_t> gauge_left, gauge_right;  // free particles of the gauge slabs
  double grip_length_m = 0;   // initial distance between the grips' inner faces' particle centres
  double gauge_x0_left = 0, gauge_x0_right = 0;  // initial mean x of the gauge slabs [m]
  double area_m2 = 0;         // nominal cross-section w h
};

/// One record of the loading curve.
struct Record {
  std::int64_t step;
  double time_s;
  double strain_nominal;  // grip displacement / grip length
  double strain_gauge;    // extensometer strain (above)
  double stress_Pa;       // mean grip reaction over w h, compression (tension) positive
  double f_left_N, f_right_N;  // x-force of the beam on each grip
  double kinetic_J;  // of the free particles (the grips' motion is the loading)
  double elastic_J;
};

/// Chooses the grips and gauge slabs of the beam in `s` (nominal width w and height h) and makes
/// the grip particles prescribed at rest. Throws std::invalid_argument when the beam is too short
/// for grips and gauge (names the lengths).
Layout setup(const Spec& spec, State& s, double w_m, double h_m);

/// Progress of a run: loading steps taken.
struct Progress {
  std::int64_t load_steps = 0;
  bool done = false;
};

/// Loading steps of the whole test.
std::int64_t loading_steps(const Spec& spec, const Layout& lay, double dt_s);

/// The record of the current state (energies updated).
Record measure(const Spec& spec, const Layout& lay, const Model& m, State& s);

/// Runs the loading from `pr` (fresh: default). `record` is called at the start, after every
/// `record_every` steps and at the end; `after_step` (if set) after every step, and a false
/// return stops the run there with `pr` telling where.
void run(const Spec& spec, const Layout& lay, const Model& m, State& s, Engine& e,
         std::int64_t record_every, const std::function<void(const Record&)>& record,
         Progress& pr, const std::function<bool(const Progress&)>& after_step = {});

}  // namespace flexdem::compression
