#pragma once
// The progress line of a long run: on a terminal one line rewritten in place every second, in a
// log (not a terminal) a new line every 30 s, so that a log of an hour's run stays readable.
#include <chrono>
#include <string>

namespace flexdem::app {

class ProgressLine {
 public:
  ProgressLine();
  /// Whether a second (30 s in a log) has passed since the last line.
  bool due() const;
  /// Prints `text` as the progress line and flushes.
  void print(const std::string& text);
  /// Ends an in-place line with a newline (nothing in a log).
  void end() const;

 private:
  bool tty_;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace flexdem::app
