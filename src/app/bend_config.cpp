#include "app/bend_config.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "app/checkpoint_policy.hpp"
#include "app/damping_config.hpp"
#include "app/specimen_config.hpp"
#include "app/static_keys.hpp"
#include "app/strength_config.hpp"
#include "app/time_stepping_config.hpp"
#include "core/errors.hpp"

namespace flexdem::app {

using cfg::Dim;

cfg::Schema bend_schema() {
  cfg::Schema s;
  s.integer("threads").def(0).ge(0).doc("Threads; 0 uses FLEXDEM_THREADS, else OMP_NUM_THREADS, else every CPU this process may use.");
  add_specimen_keys(s, {121, 8, 8});

  s.table("test", "The bending test (spec §5).");
  s.real("test.span", Dim::length).def(3.6e-3).gt(0).doc("Span L of the lower supports.");
  s.real_or_auto("test.a", Dim::length).def("auto")
      .doc("Distance a from a lower to the neighbouring upper support; \"auto\" = L/2 (3-point).");
  s.real("test.r_load", Dim::length).def(100e-6).gt(0).doc("Support radius.");
  s.real("test.v_load", Dim::velocity).def(10e-3).gt(0).doc("Loading speed of the upper support(s).");
  s.real("test.dz_max", Dim::length).def(5e-6).gt(0).doc("Final displacement.");
  s.real("test.approach_gap", Dim::length).def(10e-9).gt(0)
      .doc("Starting gap between each support and the beam; supports close it at test.v_load.");
  s.real_list("test.fit_window", Dim::none).def(std::vector<double>{0.3, 1.0})
      .doc("Fit window [start, end] as fractions of test.dz_max (default 30 % to 100 %).");
  s.real("test.ramp", Dim::none).def(0.0).ge(0).lt(1)
      .doc("Fraction of test.dz_max over which the loading speed rises smoothly (half cosine) "
           "from 0 to test.v_load; 0 (the study's procedure) starts at full speed. A ramp of 0.1 "
           "to 0.35 reduces the ringing of the beam (docs/bending.md).");
  s.boolean("test.remove_drift").def(true)
      .doc("Remove the rigid drift every step: the mean x and y velocity of the particles and "
           "the rigid rotation rate about z (frictionless supports hold none of them; "
           "docs/bending.md).");
  s.real_list("test.snapshots", Dim::none).def(std::vector<double>{0.5, 1.0})
      .doc("Displacements, as fractions of test.dz_max, at which the force network and VTK "
           "snapshots are written (the first recorded point at or beyond each).");
  s.real("test.stop_drop", Dim::none).def(0.3).ge(0).lt(1)
      .doc("With bond failure on ([strength]): the test ends once bonds have broken and the "
           "force has stayed below this fraction of its peak over a further test.stop_hold times "
           "the displacement at the peak, or at test.dz_max; 0 always runs to test.dz_max. A "
           "static run (test.solver = \"static\") ends at the first equilibrium whose control "
           "force (the force at the furthest support position reached, F_control_N) is below it "
           "(docs/static-fracture.md).");
  s.real("test.stop_hold", Dim::none).def(0.1).ge(0)
      .doc("See test.stop_drop: how long (as a fraction of the displacement at the peak force) "
           "the force must stay low, so that a momentary dip (the beam springing off a support "
           "as a break releases a stress wave) does not end the test. Explicit runs only.");
  add_static_keys(s, "the support force");
  s.real("test.break_tolerance", Dim::none).def(1e-6).gt(0).lt(0.1)
      .doc("test.solver = \"static\" with [strength]: a break event's level is found where the "
           "largest failure ratio is 1 within this, and the bonds at ratio >= 1 - this break "
           "there together (docs/static-fracture.md).");
  s.integer("test.max_break_solves").def(60).ge(2)
      .doc("test.solver = \"static\" with [strength]: equilibria solved to find one break "
           "event's level before the run stops with an error.");
  s.real("test.density_scale", Dim::none).def(1.0).gt(0)
      .doc("Multiplies every particle's mass and inertia (density scaling for quasi-static "
           "runs); the result records it.");

  s.table("run", "Time stepping and recording.");
  s.real_or_auto("run.dt", Dim::time).def("auto").gt(0).doc("Time step, or \"auto\".");
  s.real("run.dt_safety", Dim::none).def(0.7).gt(0).le(1)
      .doc("Safety factor of dt = \"auto\" on the engine's critical-step bound, which is itself "
           "1.5 to 2 times below the step where a bent beam goes unstable (docs/bending.md).");
  s.integer("run.record_every").def(100).ge(1).doc("Loading steps between recorded points.");
  s.table("output", "What is written besides result.json and the CSV files.");
  s.boolean("output.plots").def(true)
      .doc("Write the PNG plots (scripts/plot_bending.py, needs /usr/bin/python3 with numpy and "
           "matplotlib) at the end of the run.");
  add_checkpoint_keys(s, "one time step of the approach or the loading; in a static run to "
                         "fracture (test.solver = \"static\" with [strength]) one equilibrium "
                         "solved, and a checkpoint is written at the next committed one");
  add_damping_keys(s);
  return s;
}

bending::RunSpec read_bend(const cfg::Config& c) {
  const std::string& src = c.source_name();
  bending::RunSpec r;
  bending::Spec& spec = r.test;
  spec.span_m = c.real("test.span");
  spec.a_m = c.is_auto("test.a") ? 0.5 * spec.span_m : c.real("test.a");
  spec.r_load_m = c.real("test.r_load");
  spec.v_load_m_s = spec.v_approach_m_s = c.real("test.v_load");
  spec.dz_max_m = c.real("test.dz_max");
  spec.approach_gap_m = c.real("test.approach_gap");
  spec.remove_drift = c.boolean("test.remove_drift");
  spec.ramp = c.real("test.ramp");
  const double L = spec.span_m, a = spec.a_m;
  if (!(a > 0) || a > 0.5 * L * (1 + 1e-12))
    throw InputError(fmt::format("{}: key 'test.a' = {:g} m must satisfy 0 < a <= L/2 = {:g} m",
                                 src, a, 0.5 * L));
  if (!spec.three_point() && a > 0.5 * L - spec.r_load_m)
    throw InputError(fmt::format("{}: key 'test.a' = {:g} m puts the two upper cylinders (radius "
                                 "{:g} m) into each other: 4-point bending needs a <= L/2 - r_load "
                                 "= {:g} m (or a = L/2 for 3-point)",
                                 src, a, spec.r_load_m, 0.5 * L - spec.r_load_m));
  const std::vector<double> win = c.real_list("test.fit_window");
  if (win.size() != 2 || !(win[0] >= 0 && win[0] < win[1] && win[1] <= 1))
    throw InputError(fmt::format("{}: key 'test.fit_window' must be [start, end] with 0 <= start "
                                 "< end <= 1 (fractions of test.dz_max): it lies outside the "
                                 "recorded curve otherwise",
                                 src));
  r.fit_window = {win[0], win[1]};
  if (!spec.three_point() && a < 0.25 * L)
    fmt::print(stderr, "flexdem bend: warning: a/L = {:.3g} is below 0.25, outside the usual "
                       "range of the bending standards\n",
               a / L);
  r.snapshots = c.real_list("test.snapshots");
  for (double f : r.snapshots)
    if (!(f >= 0 && f <= 1))
      throw InputError(fmt::format("{}: key 'test.snapshots' holds {:g}: entries are fractions "
                                   "of test.dz_max between 0 and 1",
                                   src, f));
  std::sort(r.snapshots.begin(), r.snapshots.end());

  const StrengthSpec strength = read_strength(c);
  r.is_static = c.string("test.solver") == "static";
  bending::StaticSpec& ss = r.static_solve;
  ss.increments = static_cast<int>(c.integer("test.increments"));
  ss.fit_window = {win[0], win[1]};
  // (SIGINT / SIGTERM: the static solve stops before its next Newton iteration; it keeps no
  // checkpoint, the explicit run stops at its next step with one.)
  ss.solve = read_static_options(c);
  ss.solve.break_tolerance = c.real("test.break_tolerance");
  ss.solve.max_break_solves = static_cast<int>(c.integer("test.max_break_solves"));
  if (r.is_static && strength.failure()) {
    // What the static fracture solve cannot honour: name the key rather than ignore it.
    if (c.present("damping.viscous_rate") && c.real("damping.viscous_rate") != 0)
      throw InputError(fmt::format("{}: key 'damping.viscous_rate' = {:g} 1/s: a static run has "
                                   "no velocities to damp; leave the key out (the energy a "
                                   "break releases is booked as dissipated, docs/static-fracture.md)",
                                   src, c.real("damping.viscous_rate")));
    if (c.present("damping.local") && c.real("damping.local") != 0)
      throw InputError(fmt::format("{}: key 'damping.local' = {:g}: a static run has no "
                                   "velocities to damp; leave the key out",
                                   src, c.real("damping.local")));
  }
  r.specimen = read_specimen(c);
  r.stop_drop = c.real("test.stop_drop");
  r.stop_hold = c.real("test.stop_hold");
  r.density_scale = c.real("test.density_scale");
  r.viscous_damping_per_s = c.real("damping.viscous_rate");
  r.local_damping = c.real("damping.local");
  r.stepping = read_time_stepping(c);
  return r;
}

}  // namespace flexdem::app
