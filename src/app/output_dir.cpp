#include "app/output_dir.hpp"

#include <filesystem>
#include <stdexcept>

#include <fmt/format.h>

#include "io/state_file.hpp"

namespace flexdem::app {

namespace fs = std::filesystem;

void prepare_output_dir(const std::string& dir, bool force) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec))
      throw std::runtime_error(fmt::format("output '{}' exists and is not a directory", dir));
    if (!fs::is_empty(dir, ec) && !force)
      throw std::runtime_error(fmt::format(
          "output directory '{}' exists and is not empty; choose another with -o, or pass "
          "--force to write into it (files of the same name are replaced)",
          dir));
  } else {
    fs::create_directories(dir, ec);
    if (ec)
      throw std::runtime_error(
          fmt::format("cannot create output directory '{}': {}", dir, ec.message()));
  }
  // Probe writability now rather than at the first output, hours into a run.
  const std::string probe = (fs::path(dir) / ".flexdem-write-test").string();
  try {
    io::AtomicFile f(probe);
    f.write("ok\n");
    f.commit(false);
  } catch (const std::exception& e) {
    throw std::runtime_error(
        fmt::format("output directory '{}' is not writable: {}", dir, e.what()));
  }
  fs::remove(probe, ec);
}

void write_text_atomic(const std::string& path, const std::string& content) {
  io::AtomicFile f(path);
  f.write(content);
  f.commit(false);
}

}  // namespace flexdem::app
