#pragma once
// When a long run writes a checkpoint and when it stops: the [checkpoint] keys shared by
// `flexdem bend` and `flexdem generate` (docs/checkpoints.md), and the decision taken at each
// safe point of a run (a step boundary where the state is complete).
//
//   CheckpointPolicy pol(c, s.step, run_start);
//   ... at every safe point:
//   const auto act = pol.at(s.step);
//   if (act != CheckpointPolicy::none) write_checkpoint();
//   if (act == CheckpointPolicy::stop) throw Interrupted(pol.stopped_by(), dir, s.step);
#include <chrono>
#include <cstdint>

#include "io/config.hpp"

namespace flexdem::app {

/// Adds checkpoint.every_steps, every_wall, stop_at_step and stop_after_wall to `s`.
/// `step_meaning` says what a step is for this command (documentation only).
void add_checkpoint_keys(cfg::Schema& s, const char* step_meaning);

class CheckpointPolicy {
 public:
  enum Action { none, write, stop };
  /// `start_step`: the step the run starts (or resumes) at. `started`: when this process began
  /// the run, from which checkpoint.stop_after_wall counts (so time spent on set-up, such as a
  /// bending run generating its specimen first, counts too).
  CheckpointPolicy(const cfg::Config& c, std::int64_t start_step,
                   std::chrono::steady_clock::time_point started);

  /// The decision at a safe point reached at `step`. Step triggers fire when the step count
  /// crosses them since the previous safe point (so a run with a safe point every step fires at
  /// exactly the step, and a resumed run that starts beyond stop_at_step goes on). `stop` also
  /// means "write a checkpoint first"; a pending SIGINT / SIGTERM gives `stop`.
  Action at(std::int64_t step);
  /// The signal behind the last `stop`, or -1 for a stop the config asked for.
  int stopped_by() const { return stopped_by_; }

 private:
  std::int64_t every_steps_, stop_step_, last_step_;
  double every_wall_s_, stop_wall_s_;
  std::chrono::steady_clock::time_point t0_, last_write_;
  int stopped_by_ = 0;
};

}  // namespace flexdem::app
