#include "io/checkpoint.hpp"

#include <array>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include <fmt/format.h>

#include "io/state_file.hpp"

namespace flexdem::io {

namespace {

// 16 bytes: identifies the file type and, through the binary zero and the newline, catches text
// transfers that would corrupt it.
constexpr std::string_view kMagic{"flexdem-ckpt\0\r\n\x1a", 16};
constexpr std::uint32_t kEndianProbe = 0x01020304u;
constexpr std::string_view kEndName = "__end__";
constexpr std::uint64_t kMaxSections = 1u << 16;

template <class T>
void append(std::string& s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  s.append(b, sizeof(T));
}

const char* type_name(SectionType t) {
  switch (t) {
    case SectionType::f64: return "f64";
    case SectionType::i64: return "i64";
    case SectionType::u32: return "u32";
    case SectionType::u8: return "u8";
    case SectionType::text: return "text";
  }
  return "unknown";
}

std::size_t elem_size(SectionType t) {
  switch (t) {
    case SectionType::f64:
    case SectionType::i64: return 8;
    case SectionType::u32: return 4;
    case SectionType::u8:
    case SectionType::text: return 1;
  }
  return 0;
}

// Bounds-checked cursor over the archive bytes; every read names what it was reading when the
// bytes run out, so a truncated file gets a precise message.
struct Cursor {
  std::string_view b;
  std::size_t pos = 0;
  const std::string& name;
  [[noreturn]] void truncated(const char* what) const {
    throw CheckpointError(fmt::format("{}: truncated checkpoint: the file ends inside {} (at byte "
                                      "{} of {}); it was not completely written",
                                      name, what, pos, b.size()));
  }
  template <class T>
  T take(const char* what) {
    if (b.size() - pos < sizeof(T)) truncated(what);
    T v;
    std::memcpy(&v, b.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  std::string_view take_bytes(std::uint64_t n, const char* what) {
    if (b.size() - pos < n) truncated(what);
    const std::string_view v = b.substr(pos, static_cast<std::size_t>(n));
    pos += static_cast<std::size_t>(n);
    return v;
  }
};

}  // namespace

std::uint32_t crc32(std::string_view bytes) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t k = 0; k < 256; ++k) {
      std::uint32_t c = k;
      for (int b = 0; b < 8; ++b) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[k] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char ch : bytes) c = table[(c ^ ch) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void CheckpointWriter::put_raw(const std::string& name, SectionType t, const void* data,
                               std::size_t n, std::size_t elem) {
  if (name.empty() || name.size() > 255 || name == kEndName)
    throw std::logic_error("checkpoint section name '" + name + "' is not valid");
  for (const auto& existing : names_)
    if (existing == name) throw std::logic_error("checkpoint section '" + name + "' written twice");
  names_.push_back(name);
  const std::string_view payload(static_cast<const char*>(data), n * elem);
  const std::size_t start = body_.size();
  append<std::uint16_t>(body_, static_cast<std::uint16_t>(name.size()));
  body_ += name;
  append<std::uint8_t>(body_, static_cast<std::uint8_t>(t));
  append<std::uint64_t>(body_, n);
  body_.append(payload);
  // The checksum covers the whole section: name, type, count and data.
  append<std::uint32_t>(body_, crc32(std::string_view(body_).substr(start)));
}

void CheckpointWriter::put_text(const std::string& name, std::string_view text) {
  put_raw(name, SectionType::text, text.data(), text.size(), 1);
}

std::string CheckpointWriter::bytes() const {
  std::string out(kMagic);
  append<std::uint32_t>(out, kCheckpointVersion);
  append<std::uint32_t>(out, kEndianProbe);
  append<std::uint64_t>(out, names_.size());
  out += body_;
  // End marker: the total length of everything before it, so a file cut anywhere is detected.
  append<std::uint16_t>(out, static_cast<std::uint16_t>(kEndName.size()));
  out += kEndName;
  append<std::uint64_t>(out, static_cast<std::uint64_t>(out.size()) + 8);
  return out;
}

void CheckpointWriter::write_atomic(const std::string& path) const {
  AtomicFile f(path);
  f.write(bytes());
  f.commit(/*durable=*/true);
}

CheckpointReader CheckpointReader::read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CheckpointError(fmt::format("{}: cannot open the checkpoint: {}", path,
                                             std::strerror(errno)));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), path);
}

CheckpointReader CheckpointReader::parse(std::string_view b, const std::string& name) {
  CheckpointReader r;
  r.name_ = name;
  Cursor c{b, 0, r.name_};
  if (b.size() < kMagic.size() || b.substr(0, kMagic.size()) != kMagic) {
    if (b.size() < kMagic.size() && kMagic.substr(0, b.size()) == b) c.truncated("the magic");
    throw CheckpointError(fmt::format("{}: not a flexdem checkpoint (wrong magic bytes)", name));
  }
  c.pos = kMagic.size();
  const auto version = c.take<std::uint32_t>("the version");
  if (version != kCheckpointVersion)
    throw CheckpointError(fmt::format("{}: checkpoint format version {}, this flexdem reads version "
                                      "{}; resume it with the flexdem that wrote it",
                                      name, version, kCheckpointVersion));
  if (c.take<std::uint32_t>("the byte-order probe") != kEndianProbe)
    throw CheckpointError(fmt::format("{}: checkpoint written on a machine of the other byte order",
                                      name));
  const auto n = c.take<std::uint64_t>("the section count");
  if (n > kMaxSections)
    throw CheckpointError(fmt::format("{}: corrupted checkpoint: {} sections", name, n));
  for (std::uint64_t k = 0; k < n; ++k) {
    const std::size_t start = c.pos;
    const auto len = c.take<std::uint16_t>("a section name length");
    const std::string sname(c.take_bytes(len, "a section name"));
    if (sname.empty() || sname == kEndName)
      throw CheckpointError(fmt::format("{}: corrupted checkpoint: section {} has no valid name",
                                        name, k));
    const auto t = static_cast<SectionType>(c.take<std::uint8_t>("a section type"));
    const std::size_t es = elem_size(t);
    if (es == 0)
      throw CheckpointError(fmt::format("{}: corrupted checkpoint: section '{}' has unknown type "
                                        "{}",
                                        name, sname, static_cast<int>(t)));
    const auto count = c.take<std::uint64_t>("a section size");
    if (count > (std::numeric_limits<std::uint64_t>::max() / es) || count * es > b.size())
      throw CheckpointError(fmt::format("{}: corrupted checkpoint: section '{}' claims {} elements",
                                        name, sname, count));
    const std::string_view payload = c.take_bytes(count * es, "a section's data");
    const std::string_view whole = b.substr(start, c.pos - start);
    const auto crc = c.take<std::uint32_t>("a section checksum");
#ifndef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
    if (crc != crc32(whole))
#else
    if (false && crc != crc32(whole))
#endif
      throw CheckpointError(fmt::format("{}: corrupted checkpoint: section '{}' fails its checksum",
                                        name, sname));
    if (!r.sections_.emplace(sname, Section{t, count, std::string(payload)}).second)
      throw CheckpointError(fmt::format("{}: corrupted checkpoint: section '{}' appears twice", name,
                                        sname));
  }
  const auto elen = c.take<std::uint16_t>("the end marker");
  if (c.take_bytes(elen, "the end marker") != kEndName)
    throw CheckpointError(fmt::format("{}: corrupted checkpoint: no end marker after {} sections",
                                      name, n));
  const auto total = c.take<std::uint64_t>("the end marker");
  if (total != b.size() || c.pos != b.size())
    throw CheckpointError(fmt::format("{}: corrupted checkpoint: {} bytes, the end marker says {}",
                                      name, b.size(), total));
  return r;
}

const CheckpointReader::Section& CheckpointReader::section(const std::string& n,
                                                           SectionType t) const {
  const auto it = sections_.find(n);
  if (it == sections_.end())
    throw CheckpointError(fmt::format("{}: the checkpoint has no section '{}' (written by another "
                                      "kind of run?)",
                                      name_, n));
  if (it->second.type != t)
    throw CheckpointError(fmt::format("{}: checkpoint section '{}' holds {}, expected {}", name_, n,
                                      type_name(it->second.type), type_name(t)));
  return it->second;
}

namespace {
template <class V>
void copy_out(const std::string& payload, std::uint64_t count, V& out) {
  out.resize(static_cast<std::size_t>(count));
  if (count) std::memcpy(out.data(), payload.data(), payload.size());
}
}  // namespace

void CheckpointReader::get(const std::string& n, avec<double>& out) const {
  const Section& s = section(n, SectionType::f64);
  copy_out(s.payload, s.count, out);
}
void CheckpointReader::get(const std::string& n, std::vector<double>& out) const {
  const Section& s = section(n, SectionType::f64);
  copy_out(s.payload, s.count, out);
}
void CheckpointReader::get(const std::string& n, std::vector<std::int64_t>& out) const {
  const Section& s = section(n, SectionType::i64);
  copy_out(s.payload, s.count, out);
}
void CheckpointReader::get(const std::string& n, avec<std::uint32_t>& out) const {
  const Section& s = section(n, SectionType::u32);
  copy_out(s.payload, s.count, out);
}
void CheckpointReader::get(const std::string& n, avec<std::uint8_t>& out) const {
  const Section& s = section(n, SectionType::u8);
  copy_out(s.payload, s.count, out);
}
void CheckpointReader::get(const std::string& n, std::vector<std::uint8_t>& out) const {
  const Section& s = section(n, SectionType::u8);
  copy_out(s.payload, s.count, out);
}
double CheckpointReader::scalar_f64(const std::string& n) const {
  const Section& s = section(n, SectionType::f64);
  if (s.count != 1)
    throw CheckpointError(fmt::format("{}: checkpoint section '{}' should hold one number", name_, n));
  double v;
  std::memcpy(&v, s.payload.data(), 8);
  return v;
}
std::int64_t CheckpointReader::scalar_i64(const std::string& n) const {
  const Section& s = section(n, SectionType::i64);
  if (s.count != 1)
    throw CheckpointError(fmt::format("{}: checkpoint section '{}' should hold one number", name_, n));
  std::int64_t v;
  std::memcpy(&v, s.payload.data(), 8);
  return v;
}
std::string CheckpointReader::text(const std::string& n) const {
  return section(n, SectionType::text).payload;
}
std::size_t CheckpointReader::count(const std::string& n) const {
  const auto it = sections_.find(n);
  if (it == sections_.end())
    throw CheckpointError(fmt::format("{}: the checkpoint has no section '{}'", name_, n));
  return static_cast<std::size_t>(it->second.count);
}

}  // namespace flexdem::io
