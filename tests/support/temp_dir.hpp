#pragma once
// A temporary directory name for a test, unique per process: ctest runs tests in parallel
// processes, and a developer may run the suite while CI runs it on the same machine.
#include <unistd.h>

#include <filesystem>
#include <string>

namespace flexdem::test {

inline std::filesystem::path temp_dir(const std::string& name) {
  return std::filesystem::temp_directory_path() / (name + "-" + std::to_string(::getpid()));
}

}  // namespace flexdem::test
