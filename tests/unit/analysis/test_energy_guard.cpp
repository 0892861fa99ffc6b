// The energy guard of the loaded tests (analysis/energy_guard.hpp): quiet up to twice the work
// plus the starting energy, and past it a NumericalError naming the step, the energies, the time
// step and the loaders.
#include <gtest/gtest.h>

#include <string>

#include "analysis/energy_guard.hpp"
#include "core/errors.hpp"

namespace flexdem {
namespace {

TEST(EnergyGuard, allows_twice_the_work_plus_the_starting_energy) {
  EnergyGuard g;
  g.energy0_J = 1e-12;
  g.dt_s = 1e-9;
  EXPECT_NO_THROW(g.check(10, 0.0, 0.0));               // a beam at rest
  EXPECT_NO_THROW(g.check(10, 2 * (3e-12 + 1e-12), 3e-12));
  EXPECT_NO_THROW(g.check(10, 2e-12, -5e-12));          // negative work counts as none
}

TEST(EnergyGuard, past_it_names_the_step_the_energies_and_the_loaders) {
  EnergyGuard g;
  g.energy0_J = 1e-12;
  g.dt_s = 2e-9;
  g.loaders = "grips";
  g.tail = ", or something else";
  try {
    g.check(42, 1e-9, 3e-12);
    FAIL() << "no error";
  } catch (const NumericalError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m,
              "step 42: the kinetic energy 1e-09 J exceeds twice the work the grips have done "
              "(3e-12 J) plus the energy the beam held at the start (1e-12 J): the run is "
              "unstable; likely cause: time step too large for the stiffness (run.dt = 2e-09 s; "
              "try run.dt = \"auto\" or a smaller run.dt_safety), or something else");
  }
}

}  // namespace
}  // namespace flexdem
