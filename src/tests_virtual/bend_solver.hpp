#pragma once
// How the loading of a bending run is solved (test.solver): by explicit time steps at the
// loading speed (tests_virtual/bending.hpp), or as a static equilibrium per load increment
// (tests_virtual/bending_static.hpp). make_solver is the one place a bending run tells the two
// apart; the run (tests_virtual/bend_run.hpp) asks its solver for what differs: the time step,
// whether bonds can break, the loop, and the run facts of the result.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"
#include "integrate/time_step.hpp"
#include "io/json_writer.hpp"
#include "step/bond_breaks.hpp"
#include "tests_virtual/bending.hpp"
#include "tests_virtual/bending_static.hpp"

namespace flexdem::bending {

struct RunSpec;

/// What the run gives the solver's loop.
struct SolverHooks {
  std::function<void(const Record&)> record;
  // Explicit: after every step, with the bonds it broke; false stops the run there.
  std::function<bool(const Progress&, const std::vector<BondBreak>&)> after_step;
  // Explicit: after every loading step, whether the test is over before dz_max.
  std::function<bool()> finished;
  // Static, distributed: whether the record at dz needs the whole state (a snapshot).
  std::function<bool(double dz_m)> wants_state;
  // Static with bond failure: the bonds of each break event (rank 0); at each safe point what to
  // do (0 go on, 1 checkpoint, 2 checkpoint and stop; rank 0, by the equilibria solved so far)
  // and the checkpoint's writer (rank 0, the whole state in the run's State); the progress of a
  // resumed run (else null).
  std::function<void(const std::vector<quasi_static::StaticBreak>&)> static_breaks;
  // Static with bond failure: the end `finished` found on a snap-back branch, confirmed by the
  // force at the furthest position (StaticSpec::confirm_end).
  std::function<bool(double f_at_reach_N)> static_confirm_end;
  std::function<int(std::int64_t equilibria)> static_safe_point;
  std::function<void(const quasi_static::BreakingProgress&)> write_static_checkpoint;
  const quasi_static::BreakingProgress* static_resume = nullptr;
};

/// How the loop ended.
struct SolverEnd {
  enum Kind { done, stopped, elsewhere };
  Kind kind = done;  // stopped: after_step or the static solve's stop request; elsewhere: an MPI
                     // rank other than 0 of a distributed static solve (it records nothing)
  bool checkpointed = true;  // a stop with a checkpoint (the static solve keeps none)
  int increment = 0, total = 0;  // a static stop: the increment it stopped in, of how many
};

/// Facts of the run the result records besides the solver's own: the wall time and the steps
/// of the loop in this process, and whether the launch advised transparent huge pages.
struct RunFacts {
  double loop_wall_s = 0;
  std::int64_t loop_steps = 1;
  bool huge_pages = false;
};

class Solver {
 public:
  virtual ~Solver() = default;
  /// Prepares the model on the beam with its supports (time step; the explicit solver's engine).
  /// Sets run's dt and, unless resumed, the energy the beam holds at the start. Returns the
  /// estimate when dt = "auto" was estimated now.
  virtual std::optional<TimeStepEstimate> start(Model& m, State& s, double& dt_s,
                                                double& energy0_J, bool resumed) = 0;
  /// Loading steps (explicit) or load increments (static) of the whole test.
  virtual std::int64_t steps(const Model& m) const = 0;
  /// Whether the bonds' strengths are checked (some bond can break).
  virtual bool checks_failure() const = 0;
  /// Bonds broken so far.
  virtual std::size_t broken_bonds(const State& s) const = 0;
  /// "steps" or "increments", as the report counts s.step.
  virtual const char* step_name() const = 0;
  /// The command's first line: the beam and how it is loaded.
  virtual std::string describe(const Model& m, const State& s) const = 0;
  virtual SolverEnd run(Model& m, State& s, Progress& progress, const SolverHooks& hooks) = 0;
  /// result.json's run facts (state hash, timing) and the command's line on where the time went.
  virtual io::JsonObject result_keys(const State& s, const RunFacts& f) const = 0;
  virtual std::string report(const State& s, const RunFacts& f) const = 0;
};

/// The solver of spec.is_static; keeps a reference to `spec`.
std::unique_ptr<Solver> make_solver(const RunSpec& spec);

}  // namespace flexdem::bending
