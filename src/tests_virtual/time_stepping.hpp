#pragma once
// The time stepping of a loaded virtual test run by explicit steps (the [run] keys of bend and
// compress): the time step, given or "auto", and how often the loading curve is recorded.
#include <cstdint>
#include <optional>

#include "core/model.hpp"
#include "core/state.hpp"
#include "integrate/time_step.hpp"

namespace flexdem::virtual_test {

struct TimeStepping {
  bool dt_auto = true;
  double dt_s = 0;               // with dt_auto false
  double dt_safety = 0.7;        // of dt = "auto" on the engine's critical-step bound
  std::int64_t record_every = 100;  // loading steps between recorded points
};

/// Sets m.dt_s: for dt = "auto" dt_safety times the critical step of (m, s)
/// (integrate/time_step.hpp, Hertz stiffnesses at 1 % of the radius at least), whose estimate it
/// returns; else the given dt. Call after an Engine was built on (m, s): the estimate reads its
/// contact list.
std::optional<TimeStepEstimate> set_time_step(const TimeStepping& t, Model& m, const State& s);

}  // namespace flexdem::virtual_test
