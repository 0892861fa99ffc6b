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

/// The static keys of `c` as the run's options; SIGINT / SIGTERM stop it before its next Newton
/// iteration.
quasi_static::StaticOptions read_static_options(const cfg::Config& c);

}  // namespace flexdem::app
