#include "tests_virtual/time_stepping.hpp"

namespace flexdem::virtual_test {

std::optional<TimeStepEstimate> set_time_step(const TimeStepping& t, Model& m, const State& s) {
  if (!t.dt_auto) {
    m.dt_s = t.dt_s;
    return std::nullopt;
  }
  const TimeStepEstimate est = estimate_time_step(m, s, t.dt_safety, 0.01);
  m.dt_s = est.dt_s;
  return est;
}

}  // namespace flexdem::virtual_test
