#pragma once
#include <string>

namespace flexdem::app {

/// Makes sure `dir` can receive a run's outputs: creates it (and parents) if missing; refuses an
/// existing non-empty directory unless `force`; checks it is writable. Throws std::runtime_error
/// with a message naming the directory and the remedy.
void prepare_output_dir(const std::string& dir, bool force);

/// Writes `content` to dir/name atomically (temporary file, then rename).
void write_text_atomic(const std::string& path, const std::string& content);

}  // namespace flexdem::app
