#pragma once
// The PNG plots of a run come from the Python scripts in scripts/ (Debian's python3, numpy and
// matplotlib). A missing interpreter or library is not an error of the run: the outputs are
// complete without the plots, and the message says how to make them later.
#include <string>
#include <vector>

namespace flexdem::app {

/// Runs `/usr/bin/python3 scripts/<script> <args...>` from the source tree flexdem was built
/// from. Returns true when the script succeeded; otherwise prints a warning naming the command to
/// run by hand and returns false.
bool run_plot_script(const std::string& script, const std::vector<std::string>& args);

/// The command line that run_plot_script runs (for messages).
std::string plot_command(const std::string& script, const std::vector<std::string>& args);

}  // namespace flexdem::app
