// The time step of a loaded virtual test (tests_virtual/time_stepping.hpp): a given dt is taken as
// it is; "auto" is the safety factor times the engine's critical-step bound, and says so.
#include <gtest/gtest.h>

#include "step/engine.hpp"
#include "support/scenes.hpp"
#include "tests_virtual/time_stepping.hpp"

namespace flexdem::virtual_test {
namespace {

TEST(TimeStepping, a_given_dt_is_kept_and_auto_is_the_safety_times_the_critical_step) {
  Model m = testing::alumina_model(1e-9);
  State s;
  testing::bonded_lattice(m, s, {4, 2, 2}, 32e-6, 15e-6, 1e15, 1e15 / 1.16, 11e-6, 3e-6);
  Engine e(m, s);
  TimeStepping t;
  t.dt_auto = false;
  t.dt_s = 1e-9;
  EXPECT_FALSE(set_time_step(t, m, s).has_value());
  EXPECT_EQ(m.dt_s, 1e-9);
  t.dt_auto = true;
  t.dt_safety = 0.5;
  const auto est = set_time_step(t, m, s);
  ASSERT_TRUE(est.has_value());
  EXPECT_EQ(m.dt_s, est->dt_s);
  EXPECT_DOUBLE_EQ(est->dt_s, 0.5 * est->critical_s);
  EXPECT_GT(est->critical_s, 0.0);
}

}  // namespace
}  // namespace flexdem::virtual_test
