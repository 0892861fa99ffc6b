#pragma once
// The bending test of tests_virtual/bending.hpp solved quasi-statically (spec §9,
// test.solver = "static"): the same supports, loaded by displacement control in increments, with
// the static equilibrium of the bonded network found at each (quasi_static/newton.hpp). There is
// no time, no loading speed and no kinetic energy; the records carry the loading time an explicit
// run at test.v_load would have reached, so the two series line up.
//
// Loading: the supports are placed touching the beam (approach gap 0; the approach an explicit
// run needs is not). Increment 0 is the specimen as given with the supports touching (not
// solved: its own small imbalance is taken in by increment 1's solve, bending_static.cpp);
// increment k moves the upper support(s) down to dz = min(k h, dz_max), with
// h = (fit end - fit start) dz_max / increments, so `increments` points fall in the fit window.
// Each Newton solve starts from the previous increment's displacements scaled to the new step
// (the linear predictor). The protocol on quasi_static/static_run.hpp, which owns the solve and
// its distribution over MPI ranks.
#include <array>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>

#include "core/model.hpp"
#include "core/state.hpp"
#include "quasi_static/static_run.hpp"
#include "tests_virtual/bending.hpp"

namespace flexdem::bending {

struct StaticSpec {
  int increments = 10;              // load increments over the fit window
  std::array<double, 2> fit_window = {0.3, 1.0};
  // The solve's options (quasi_static/static_run.hpp): tolerance (against the support force),
  // iterations, linear method, PETSc options, the stop request (a run's SIGINT / SIGTERM flag;
  // run_static then throws StaticStopped). Drift removal, the contact margin and the step limit
  // are set by run_static from the test.
  quasi_static::StaticOptions solve;
  // With MPI (a distributed run: each rank holds only its slab, quasi_static/slab.hpp): whether
  // the record of the increment at the upper support's displacement dz [m] needs the whole
  // state in `s` on rank 0 (a snapshot of the force network or the VTK files). Empty: never.
  std::function<bool(double dz_m)> wants_state;
  // Bond failure (docs/static-fracture.md): whether bonds can break, the bonds of each break
  // event (on rank 0), and after each record whether the test is over (asked on rank 0).
  bool failure = false;
  std::function<void(const std::vector<quasi_static::StaticBreak>&)> on_breaks;
  std::function<bool()> finished;
  // On a snap-back branch, when `finished` said yes: whether the force on the upper supports
  // [N] at the furthest position reached, with the bonds the beam has now, confirms it (rank 0).
  // Empty: `finished` decides alone.
  std::function<bool(double f_at_reach_N)> confirm_end;
  // Checkpoints of a run with failure, at its safe points (quasi_static/static_run.hpp): what to
  // do there, asked on rank 0 with the equilibria solved so far (0: go on, 1: write a
  // checkpoint, 2: write one and stop); the writer, called on rank 0 with the whole state in
  // `s`; and the progress of the checkpoint a resumed run goes on from (else null).
  std::function<int(std::int64_t equilibria)> safe_point;
  std::function<void(const quasi_static::BreakingProgress&)> write_checkpoint;
  const quasi_static::BreakingProgress* resume = nullptr;
};

/// Thrown by run_static when StaticSpec::stop_requested asked it to stop, in an increment (the
/// increments before it are recorded).
using StaticStopped = quasi_static::StaticStopped;
/// What the static solve did (quasi_static/static_run.hpp).
using StaticStats = quasi_static::StaticStats;

/// Total increments from 0 to dz_max (increment 0 not counted).
int static_increments(const StaticSpec& ss);

/// Runs the test on (m, s) with the supports already added (add_supports). `record` is called for
/// every increment, increment 0 included; `step` in the record is the increment number.
///
/// On more than one MPI process with an iterative linear method the run is distributed: each
/// rank takes its slab of `s` (quasi_static/slab.hpp) and `s` is emptied of its particles,
/// bonds and candidates on every rank; its bodies, step, time and energies stay current. Only
/// rank 0 records, with the whole state gathered into `s` where StaticSpec::wants_state asks,
/// and `s` is whole again on rank 0 (only) when run_static returns. The factor's method keeps
/// every particle on every rank (its support update reads the columns at any contact).
StaticStats run_static(const Spec& spec, const StaticSpec& ss, const Model& m, State& s,
                       Progress& progress, const std::function<void(const Record&)>& record);

}  // namespace flexdem::bending
