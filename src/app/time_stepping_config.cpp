#include "app/time_stepping_config.hpp"

namespace flexdem::app {

virtual_test::TimeStepping read_time_stepping(const cfg::Config& c) {
  virtual_test::TimeStepping t;
  t.dt_auto = c.is_auto("run.dt");
  if (!t.dt_auto) t.dt_s = c.real("run.dt");
  t.dt_safety = c.real("run.dt_safety");
  t.record_every = c.integer("run.record_every");
  return t;
}

}  // namespace flexdem::app
