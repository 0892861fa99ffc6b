#include "app/plots.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <sys/wait.h>

#include <fmt/format.h>

namespace flexdem::app {

namespace {

constexpr const char* kPython = "/usr/bin/python3";

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char ch : s) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

std::string script_path(const std::string& script) {
  return std::string(FLEXDEM_SOURCE_DIR) + "/scripts/" + script;
}

}  // namespace

std::string plot_command(const std::string& script, const std::vector<std::string>& args) {
  // Appends piece by piece: GCC 12 reports a false -Wrestrict on `" " + std::string`.
  std::string cmd = kPython;
  cmd += ' ';
  cmd += shell_quote(script_path(script));
  for (const auto& a : args) {
    cmd += ' ';
    cmd += shell_quote(a);
  }
  return cmd;
}

bool run_plot_script(const std::string& script, const std::vector<std::string>& args) {
  const std::string cmd = plot_command(script, args);
  if (!std::filesystem::exists(kPython) || !std::filesystem::exists(script_path(script))) {
    fmt::print(stderr, "flexdem: warning: no plots: {} or {} is missing; the other outputs are "
                       "complete\n", kPython, script_path(script));
    return false;
  }
  std::fflush(stdout);
  const int st = std::system(cmd.c_str());
  if (st != 0) {
    fmt::print(stderr, "flexdem: warning: the plot script failed (status {}); the other outputs "
                       "are complete. To retry: {}\n",
               WIFEXITED(st) ? WEXITSTATUS(st) : -1, cmd);
    return false;
  }
  return true;
}

}  // namespace flexdem::app
