#pragma once
// The bodies of the fuzz targets, shared by the libFuzzer executables (fuzz/fuzz_*.cpp, built
// with clang) and by the regression test that replays the corpus under the normal build
// (tests/unit/io/test_fuzz_corpus.cpp). Each returns normally for input that is accepted or
// rejected with the reader's own error type; any other exception escapes, and a crash is a crash.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "app/bend_config.hpp"
#include "io/checkpoint.hpp"
#include "io/checkpoint_state.hpp"
#include "io/config.hpp"
#include "io/state_file.hpp"

namespace flexdem::fuzz {

/// The TOML config loader against the bending schema (the largest one). A first line
/// "#set KEY=VALUE" (a TOML comment) is also given as a --set override.
inline void config(std::string_view bytes) {
  static const cfg::Schema schema = app::bend_schema();
  const std::string text(bytes);
  std::vector<std::string> overrides;
  const auto nl = text.find('\n');
  if (nl != std::string::npos && text.rfind("#set ", 0) == 0) overrides.push_back(text.substr(5, nl - 5));
  try {
    const auto c = cfg::Config::from_string(text, "fuzz.toml", schema, overrides);
    (void)c.resolved_toml();
  } catch (const cfg::ConfigError&) {
  }
}

/// The specimen (state file) reader; it takes a path, so the bytes go to a scratch file.
inline void state_file(std::string_view bytes) {
  static const std::string path = "/tmp/flexdem-fuzz-state-" + std::to_string(::getpid());
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return;
  std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
  try {
    (void)io::read_state(path);
  } catch (const io::StateFileError&) {
  }
}

/// The checkpoint reader and the restore of an engine state from it.
inline void checkpoint(std::string_view bytes) {
  try {
    const auto r = io::CheckpointReader::parse(bytes, "fuzz.bin");
    State s;
    io::load_state(r, s);
  } catch (const io::CheckpointError&) {
  }
}

}  // namespace flexdem::fuzz
