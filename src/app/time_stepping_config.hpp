#pragma once
// The [run] keys of the loaded virtual tests (bend, compress: run.dt, run.dt_safety,
// run.record_every; each command's schema declares them with its own defaults and docs) read
// into their TimeStepping (tests_virtual/time_stepping.hpp).
#include "io/config.hpp"
#include "tests_virtual/time_stepping.hpp"

namespace flexdem::app {

virtual_test::TimeStepping read_time_stepping(const cfg::Config& c);

}  // namespace flexdem::app
