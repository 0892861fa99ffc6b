#include "app/progress_line.hpp"

#include <cstdio>

#include <unistd.h>

#include <fmt/format.h>

namespace flexdem::app {

ProgressLine::ProgressLine()
    : tty_(isatty(fileno(stdout)) != 0), last_(std::chrono::steady_clock::now()) {}

bool ProgressLine::due() const {
  const double since =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - last_).count();
  return since >= (tty_ ? 1.0 : 30.0);
}

void ProgressLine::print(const std::string& text) {
  fmt::print("{}{}{}", tty_ ? "\r" : "", text, tty_ ? "" : "\n");
  std::fflush(stdout);
  last_ = std::chrono::steady_clock::now();
}

void ProgressLine::end() const {
  if (tty_) fmt::print("\n");
}

}  // namespace flexdem::app
