#pragma once
// Runs the flexdem binary built with the tests and captures its output and exit status.
#include <array>
#include <cstdio>
#include <string>

#include <sys/wait.h>

namespace flexdem::testing {

struct CliResult {
  int status;          // exit status, -1 when the process did not exit normally
  std::string output;  // stdout and stderr together
};

inline CliResult run_flexdem(const std::string& args) {
  const std::string cmd = std::string(FLEXDEM_BINARY) + " " + args + " 2>&1";
  std::FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p)) out += buf.data();
  const int st = pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

}  // namespace flexdem::testing
