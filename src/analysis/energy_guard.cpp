#include "analysis/energy_guard.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "core/errors.hpp"

namespace flexdem {

void EnergyGuard::check(std::int64_t step, double kinetic_J, double work_J) const {
  if (kinetic_J > 2.0 * (std::max(0.0, work_J) + energy0_J) + 1e-15)
    throw NumericalError(fmt::format(
        "step {}: the kinetic energy {:.3g} J exceeds twice the work the {} have done ({:.3g} J) "
        "plus the energy the beam held at the start ({:.3g} J): the run is unstable; likely "
        "cause: time step too large for the stiffness (run.dt = {:.3g} s; try run.dt = \"auto\" "
        "or a smaller run.dt_safety){}",
        step, kinetic_J, loaders, work_J, energy0_J, dt_s, tail));
}

}  // namespace flexdem
