#pragma once
// Versioned text checkpoint of particles and bonds with a lossless round trip: every double is
// written as the shortest decimal that parses back to the same bits, so a restart from a state
// file continues exactly like the run that wrote it. The format is specified in
// docs/file-formats.md; keep the two in step.
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>

#include "core/bond_laws.hpp"
#include "core/particles.hpp"

namespace flexdem::io {

/// Version written to the magic line. Bump it on any change an older reader cannot parse (new or
/// reordered columns, new sections); readers reject versions they do not know and read every
/// older one. Version 2 added the bond strengths sigma_c and tau_c (a version-1 file reads with
/// +inf, bonds that never break); version 3 has one bond section per law (`bonds <law> <count>`)
/// and drops the `law` column.
inline constexpr int kStateFileVersion = 3;

struct StateFile {
  Particles particles;  // forces and torques are not stored; read back as zero
  BondSet bonds;        // per law; read back sorted by (id_i, id_j), storage indices from ids
  /// Free key/value metadata (e.g. "box_m", "seed", "flexdem_version"). Keys match
  /// [A-Za-z0-9_.-]+; values are arbitrary single-line text (no '\n' or '\r'), kept verbatim.
  std::map<std::string, std::string> meta;
  double time_s = 0;
  std::int64_t step = 0;
  bool use_contact_radius = false;
};

/// A state file that cannot be read. what() is "<file>:<line>: <problem>" like a compiler
/// diagnostic, so the message alone points at the offending line.
class StateFileError : public std::runtime_error {
 public:
  StateFileError(const std::string& file, std::int64_t line, const std::string& problem);
  const std::string& file() const { return file_; }
  /// 1-based line number; 0 when the problem is not tied to a line (e.g. cannot open).
  std::int64_t line() const { return line_; }

 private:
  std::string file_;
  std::int64_t line_;
};

/// Writes `state` to `path` atomically (temporary file in the same directory, fsync, rename), so
/// a crash never leaves a half-written checkpoint under the final name. Throws
/// std::invalid_argument for content the reader would reject (inconsistent array sizes, invalid
/// metadata, non-finite numbers, duplicate particle ids, bonds with id_i >= id_j or unknown ids)
/// and std::runtime_error for I/O failures.
void write_state(const std::string& path, const StateFile& state);

/// Reads a state file written by write_state (or by hand, following the format). Throws
/// StateFileError naming the file, the line and what is wrong.
StateFile read_state(const std::string& path);

/// Writes a file under a temporary name in the destination directory and renames it over `path`
/// on commit(), so readers (ParaView, a restarting run) never see a partial file. Shared by the
/// io writers. Without commit() the temporary file is removed on destruction. Errors throw
/// std::runtime_error naming the path and strerror(errno).
class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(std::string_view bytes);
  /// Closes and renames the file into place. `durable` fsyncs first, which checkpoints want and
  /// frequent visualisation snapshots can skip.
  void commit(bool durable);

 private:
  [[noreturn]] void fail(const std::string& action, int err);
  std::string path_, tmp_path_;
  int fd_ = -1;
};

}  // namespace flexdem::io
