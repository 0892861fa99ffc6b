#include "app/checkpoint_policy.hpp"

#include <fmt/format.h>

#include "app/interrupt.hpp"

namespace flexdem::app {

using cfg::Dim;

void add_checkpoint_keys(cfg::Schema& s, const char* step_meaning) {
  s.table("checkpoint", fmt::format("Checkpoints for resuming the run exactly (flexdem resume DIR; "
                                    "docs/checkpoints.md). A step here is {}.",
                                    step_meaning));
  s.integer("checkpoint.every_steps").def(0).ge(0)
      .doc("Write DIR/checkpoint.bin every this many steps; 0: not by steps.");
  s.real("checkpoint.every_wall", Dim::time).def(600.0).ge(0)
      .doc("Write DIR/checkpoint.bin after this much wall time since the last one; 0: not by "
           "time.");
  s.integer("checkpoint.stop_at_step").def(0).ge(0)
      .doc("Checkpoint and stop at this step (exit status 75), e.g. to split a run into jobs; 0: "
           "run to the end.");
  s.real("checkpoint.stop_after_wall", Dim::time).def(0.0).ge(0)
      .doc("Checkpoint and stop after this much wall time (exit status 75), e.g. inside a batch "
           "job's time limit; 0: no limit.");
}

CheckpointPolicy::CheckpointPolicy(const cfg::Config& c, std::int64_t start_step,
                                   std::chrono::steady_clock::time_point started)
    : every_steps_(c.integer("checkpoint.every_steps")),
      stop_step_(c.integer("checkpoint.stop_at_step")),
      last_step_(start_step),
      every_wall_s_(c.real("checkpoint.every_wall")),
      stop_wall_s_(c.real("checkpoint.stop_after_wall")),
      t0_(started),
      last_write_(std::chrono::steady_clock::now()) {}

CheckpointPolicy::Action CheckpointPolicy::at(std::int64_t step) {
  const auto now = std::chrono::steady_clock::now();
  const std::int64_t prev = last_step_;
  last_step_ = step;
  const int sig = interrupt_signal();
  const bool stop_now =
      sig != 0 || (stop_step_ > 0 && prev < stop_step_ && step >= stop_step_) ||
      (stop_wall_s_ > 0 && std::chrono::duration<double>(now - t0_).count() >= stop_wall_s_);
  if (stop_now) {
    stopped_by_ = sig != 0 ? sig : -1;
    last_write_ = now;
    return stop;
  }
  const bool by_steps = every_steps_ > 0 && step / every_steps_ > prev / every_steps_;
  const bool by_wall =
      every_wall_s_ > 0 && std::chrono::duration<double>(now - last_write_).count() >= every_wall_s_;
  if (by_steps || by_wall) {
    last_write_ = now;
    return write;
  }
  return none;
}

}  // namespace flexdem::app
