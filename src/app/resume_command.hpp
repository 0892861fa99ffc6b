#pragma once
// `flexdem resume DIR`: continues whatever was interrupted in DIR (docs/checkpoints.md):
//  - a bending run (DIR/checkpoint.bin of kind "bend"),
//  - a generator run (DIR/checkpoint.bin of kind "generate"),
//  - a bending run interrupted while generating its specimen (DIR/config.resolved.toml of a
//    bending run, and DIR/specimen/checkpoint.bin),
//  - a sweep (DIR/sweep.resume): finished cases are kept, an interrupted one resumes from its
//    checkpoint, the rest run.
#include <string>
#include <vector>

#include "io/checkpoint.hpp"

namespace flexdem::app {

struct ResumeOptions {
  std::string dir;
  std::vector<std::string> overrides;  // e.g. threads=2 (results do not depend on it)
  std::string command_line;
};

int resume_command(const ResumeOptions& opt);

/// Reads a run's checkpoint and checks that this flexdem wrote it and that it is of `kind`
/// ("bend", "generate"; empty: any). Throws io::CheckpointError naming the file otherwise.
io::CheckpointReader read_run_checkpoint(const std::string& path, const std::string& kind = "");

/// The command recorded in a resolved config ("# command: ..."), or `fallback` when it has none.
std::string resolved_command(const std::string& resolved_config_path, const std::string& fallback);

}  // namespace flexdem::app
