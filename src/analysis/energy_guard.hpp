#pragma once
// The energy guard of a loaded test. The beam has no energy sources: the kinetic energy cannot
// exceed the work its loaders (the supports of a bending test, the grips of a compression test)
// have done on it plus the energy it held at the start (about 0 for a relaxed specimen). Twice that
// means the explicit integration is unstable; the guard stops the run before the numbers become
// NaN, with a message that names the likely cause.
#include <cstdint>
#include <string>

namespace flexdem {

struct EnergyGuard {
  double energy0_J = 0;             // kinetic plus elastic energy at the start
  double dt_s = 0;                  // the time step, named in the message
  std::string loaders = "supports"; // what does the work ("the supports have done")
  std::string tail;                 // the message's end: further causes, what is kept
  /// Throws NumericalError when kinetic_J > 2 (max(0, work_J) + energy0_J) + 1e-15 J (the
  /// margin keeps a beam at rest, where both sides are 0, from tripping it).
  void check(std::int64_t step, double kinetic_J, double work_J) const;
};

}  // namespace flexdem
