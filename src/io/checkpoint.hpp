#pragma once
// Binary checkpoint archive: named, typed arrays and text blocks, each section with a CRC-32, in a
// versioned container with an end marker, so a truncated or corrupted file is detected and named
// instead of resuming from garbage. Doubles are stored as their bits: a run resumed from a
// checkpoint continues bit for bit. The layout is specified in docs/file-formats.md
// ("Checkpoint"); keep the two in step.
//
//   CheckpointWriter w;
//   w.put("particles.x", s.particles.x);
//   w.put_text("bend.phase", "loading");
//   w.write_atomic(dir + "/checkpoint.bin");        // temporary file, fsync, rename
//   CheckpointReader r = CheckpointReader::read(dir + "/checkpoint.bin");
//   r.get("particles.x", s.particles.x);              // throws CheckpointError when absent
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "core/aligned.hpp"

namespace flexdem::io {

/// Format version written after the magic; readers reject versions they do not know.
inline constexpr std::uint32_t kCheckpointVersion = 1;

/// A checkpoint that cannot be read (missing, truncated, corrupted, another version, a missing or
/// mistyped section). The message names the file and the problem.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class SectionType : std::uint8_t { f64 = 1, i64 = 2, u32 = 3, u8 = 4, text = 5 };

class CheckpointWriter {
 public:
  void put(const std::string& name, const avec<double>& v) { put_raw(name, SectionType::f64, v.data(), v.size(), 8); }
  void put(const std::string& name, const std::vector<double>& v) { put_raw(name, SectionType::f64, v.data(), v.size(), 8); }
  void put(const std::string& name, const std::vector<std::int64_t>& v) { put_raw(name, SectionType::i64, v.data(), v.size(), 8); }
  void put(const std::string& name, const avec<std::uint32_t>& v) { put_raw(name, SectionType::u32, v.data(), v.size(), 4); }
  void put(const std::string& name, const avec<std::uint8_t>& v) { put_raw(name, SectionType::u8, v.data(), v.size(), 1); }
  void put(const std::string& name, const std::vector<std::uint8_t>& v) { put_raw(name, SectionType::u8, v.data(), v.size(), 1); }
  void put_scalar(const std::string& name, double v) { put_raw(name, SectionType::f64, &v, 1, 8); }
  void put_scalar(const std::string& name, std::int64_t v) { put_raw(name, SectionType::i64, &v, 1, 8); }
  void put_text(const std::string& name, std::string_view text);
  /// The whole archive as bytes.
  std::string bytes() const;
  /// Writes the archive atomically and durably (temporary file, fsync, rename).
  void write_atomic(const std::string& path) const;

 private:
  void put_raw(const std::string& name, SectionType t, const void* data, std::size_t n,
               std::size_t elem);
  std::string body_;
  std::vector<std::string> names_;
};

class CheckpointReader {
 public:
  /// Reads and verifies a whole archive (magic, version, every section's CRC, the end marker).
  static CheckpointReader read(const std::string& path);
  /// As read(), from bytes in memory; `name` is used in messages.
  static CheckpointReader parse(std::string_view bytes, const std::string& name);

  bool has(const std::string& name) const { return sections_.count(name) != 0; }
  void get(const std::string& name, avec<double>& out) const;
  void get(const std::string& name, std::vector<double>& out) const;
  void get(const std::string& name, std::vector<std::int64_t>& out) const;
  void get(const std::string& name, avec<std::uint32_t>& out) const;
  void get(const std::string& name, avec<std::uint8_t>& out) const;
  void get(const std::string& name, std::vector<std::uint8_t>& out) const;
  double scalar_f64(const std::string& name) const;
  std::int64_t scalar_i64(const std::string& name) const;
  std::string text(const std::string& name) const;
  /// Element count of a section (throws when absent).
  std::size_t count(const std::string& name) const;
  const std::string& name() const { return name_; }

 private:
  struct Section {
    SectionType type;
    std::uint64_t count;
    std::string payload;
  };
  const Section& section(const std::string& name, SectionType t) const;
  std::string name_;
  std::map<std::string, Section> sections_;
};

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320) of `bytes`.
std::uint32_t crc32(std::string_view bytes);

}  // namespace flexdem::io
