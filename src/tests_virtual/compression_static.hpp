#pragma once
// The uniaxial test of tests_virtual/compression.hpp solved quasi-statically (test.solver =
// "static"): the same grips, gauge sections and measures, with the static equilibrium of the
// bonded network at each increment of the grips' travel (quasi_static/static_run.hpp). The
// grips' particles are prescribed: each keeps the displacement its grip has travelled, along x
// only, without turning. Increment k moves each grip by min(k h, u_max), u_max = strain_max
// times half the grip-to-grip length, with h = (fit end - fit start) u_max / increments, so that
// `increments` points fall in the fit window. There is no time and no kinetic energy; the
// records carry the loading time an explicit run at v_load would have reached without its ramp.
#include <functional>
#include <string>

#include "core/model.hpp"
#include "core/state.hpp"
#include "quasi_static/static_run.hpp"
#include "tests_virtual/compression.hpp"

namespace flexdem::compression {

struct StaticSpec {
  int increments = 10;              // load increments over the fit window
  std::array<double, 2> fit_window = {0.3, 1.0};  // fractions of strain_max
  quasi_static::StaticOptions solve;  // the solve's options (remove_drift and margins are set here)
};

/// Increments from 0 to strain_max (increment 0 not counted).
int static_increments(const StaticSpec& ss);

/// Runs the test on (m, s) with the grips and gauges of `lay` (setup). `record` is called for
/// every increment, increment 0 included, on the process that writes; `step` in the record is
/// the increment number.
quasi_static::StaticStats run_static(const Spec& spec, const Layout& lay, const StaticSpec& ss,
                                     const Model& m, State& s,
                                     const std::function<void(const Record&)>& record);

}  // namespace flexdem::compression
