#pragma once
// Clean interruption of long runs. The first SIGINT or SIGTERM only sets a flag: the run finishes
// its current step, writes a checkpoint and everything recorded so far, and exits with 128 + the
// signal number (130, 143), saying how to resume. A second SIGINT aborts at once.
#include <cstdint>
#include <stdexcept>
#include <string>

namespace flexdem::app {

/// Installs the handlers (idempotent).
void install_interrupt_handlers();

/// The signal that asked the run to stop, or 0.
int interrupt_signal();

/// Thrown by a run that stopped at a checkpoint, on a signal (signal > 0) or because the config
/// asked it to (checkpoint.stop_at_step / stop_after_wall; signal = -1).
struct Interrupted : std::runtime_error {
  Interrupted(int sig, std::string dir, std::int64_t step);
  /// A run without a checkpoint to continue from: "interrupted (SIGINT) " + `where`.
  Interrupted(int sig, std::string dir, std::int64_t step, const std::string& where);
  int signal;
  std::string dir;
  std::int64_t step;
  /// False for a run without a checkpoint (the second constructor): the static solve.
  bool checkpointed = true;
  /// 130 for SIGINT, 143 for SIGTERM, 128 + n for another signal n, 75 (EX_TEMPFAIL) for a
  /// requested stop.
  int exit_status() const;
};

}  // namespace flexdem::app
