#pragma once
// The config keys of a quasi-static run (test.solver = "static"), shared by the tests that have
// one (flexdem compress; flexdem bend has the same keys), and their reading into the run's
// options (quasi_static/static_run.hpp).
#include <string>

#include "io/config.hpp"
#include "quasi_static/static_run.hpp"

namespace flexdem::app {

/// test.solver, test.increments, test.tolerance, test.max_iterations, test.linear_solver,
/// test.petsc_options. `reference` names the force Newton's residual is measured against.
void add_static_keys(cfg::Schema& s, const std::string& reference);

/// An InputError naming the file, the key and the option when test.petsc_options has an option
/// the linear solver does not read or a value PETSc refuses (quasi_static/petsc_options.hpp).
void check_petsc_options(const cfg::Config& c);

/// The static keys of `c` as the run's options, test.petsc_options checked when test.solver is
/// "static"; SIGINT / SIGTERM stop the run before its next Newton iteration.
quasi_static::StaticOptions read_static_options(const cfg::Config& c);

}  // namespace flexdem::app
