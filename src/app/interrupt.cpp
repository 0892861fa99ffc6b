#include "app/interrupt.hpp"

#include <csignal>

#include <fmt/format.h>

namespace flexdem::app {

namespace {

volatile std::sig_atomic_t g_signal = 0;

extern "C" void on_signal(int sig) {
  if (g_signal != 0 && sig == SIGINT) {
    // Second Ctrl-C: the user does not want to wait for the checkpoint.
    std::signal(SIGINT, SIG_DFL);
    std::raise(SIGINT);
    return;
  }
  g_signal = sig;
}

}  // namespace

void install_interrupt_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

int interrupt_signal() { return g_signal; }

namespace {
std::string signal_name(int sig) {
  return sig == SIGINT    ? "interrupted (SIGINT)"
         : sig == SIGTERM ? "terminated (SIGTERM)"
         : sig > 0        ? fmt::format("stopped by signal {}", sig)
                          : std::string("stopped as the config asked (checkpoint.stop_at_step / "
                                        "checkpoint.stop_after_wall)");
}
}  // namespace

Interrupted::Interrupted(int sig, std::string d, std::int64_t st)
    : std::runtime_error(fmt::format(
          "{} at step {}; a checkpoint and everything recorded so far are in {}/. Continue with: "
          "flexdem resume {}",
          signal_name(sig), st, d, d)),
      signal(sig),
      dir(std::move(d)),
      step(st) {}

Interrupted::Interrupted(int sig, std::string d, std::int64_t st, const std::string& where)
    : std::runtime_error(fmt::format("{} {}", signal_name(sig), where)),
      signal(sig),
      dir(std::move(d)),
      step(st),
      checkpointed(false) {}

int Interrupted::exit_status() const { return signal > 0 ? 128 + signal : 75; }

}  // namespace flexdem::app
