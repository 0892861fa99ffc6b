#include "io/state_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <concepts>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <numeric>
#include <utility>
#include <vector>

#include <fmt/format.h>

namespace flexdem::io {

// ------------------------------------------------------------------------------------------------
// Errors and atomic files

StateFileError::StateFileError(const std::string& file, std::int64_t line,
                               const std::string& problem)
    : std::runtime_error(line > 0 ? fmt::format("{}:{}: {}", file, line, problem)
                                  : fmt::format("{}: {}", file, problem)),
      file_(file),
      line_(line) {}

namespace {
// Distinguishes temporary files of one process (several writers may run on threads at once);
// the pid distinguishes processes writing next to each other.
std::atomic<unsigned> g_tmp_counter{0};
}  // namespace

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  for (int attempt = 0;; ++attempt) {
    tmp_path_ = fmt::format("{}.tmp.{}.{}", path_, ::getpid(), g_tmp_counter.fetch_add(1));
    // 0666 lets the umask decide permissions, as for any other file the user creates; O_EXCL
    // makes sure a stale temporary file of a crashed run is never written into.
    fd_ = ::open(tmp_path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd_ >= 0) return;
    const int err = errno;
    if (err != EEXIST || attempt >= 100) {
      tmp_path_.clear();  // nothing of ours to remove
      fail("cannot create temporary file", err);
    }
  }
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!tmp_path_.empty()) ::unlink(tmp_path_.c_str());
}

void AtomicFile::fail(const std::string& action, int err) {
  throw std::runtime_error(fmt::format("{}: {}: {}", path_, action, std::strerror(err)));
}

void AtomicFile::write(std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd_, bytes.data(), bytes.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("cannot write", errno);
    }
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

void AtomicFile::commit(bool durable) {
  if (durable && ::fsync(fd_) != 0) fail("cannot sync", errno);
  const int fd = std::exchange(fd_, -1);
  if (::close(fd) != 0) fail("cannot close", errno);
  if (::rename(tmp_path_.c_str(), path_.c_str()) != 0) fail("cannot rename into place", errno);
  tmp_path_.clear();
  if (durable) {
    // The rename itself lives in the directory; sync it too so the new name survives a crash.
    // Best effort: some file systems refuse fsync on directories.
    std::filesystem::path dir = std::filesystem::path(path_).parent_path();
    if (dir.empty()) dir = ".";
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
      ::fsync(dfd);
      ::close(dfd);
    }
  }
}

// ------------------------------------------------------------------------------------------------
// Format constants shared by writer and reader

namespace {

constexpr std::string_view kMagic = "flexdem-state";

constexpr std::array<std::string_view, 20> kParticleColumns = {
    "id",       "x",           "y",        "z",     "vx", "vy", "vz",     "wx",
    "wy",       "wz",          "qw",       "qx",    "qy", "qz", "radius", "contact_radius",
    "inv_mass", "inv_inertia", "material", "motion"};

// Bond columns of a law L: id_i id_j, the law's parameter fields, intact, the law's history
// fields (L::fields, whose parameters come first); versions 1 and 2 (the parallel bond alone)
// also had a `law` column after id_j, always 0. A file of an older version lacks the fields that
// came later (Field::since_version); their rows get Field::absent_value.
template <class L>
constexpr bool valid_field_list() {
  std::size_t c = 0;
  while (c < L::fields.size() && L::fields[c].kind == laws::FieldKind::parameter) ++c;
  for (; c < L::fields.size(); ++c)
    if (L::fields[c].kind != laws::FieldKind::history) return false;
  for (const auto& f : L::fields)
    if (f.since_version < 1 || f.since_version > kStateFileVersion) return false;
  return true;
}
template <class... T>
constexpr bool valid_field_lists(const BondSetOf<T...>*) {
  return (valid_field_list<typename T::Law>() && ...);
}
static_assert(valid_field_lists(static_cast<const BondSetBase*>(nullptr)),
              "a bond law lists its parameter fields before its history fields, and each field's "
              "since_version lies between 1 and the current state file version");

/// The first version with one section per law; before it the parallel bond was the only law.
constexpr int kVersionBondSections = 3;

/// The bond columns of law L in one file version: names[k] is file column k; law_col[k] the
/// law's column it holds, or one of the fixed columns below.
template <class L>
struct BondLayout {
  static constexpr std::size_t kIdI = 1000, kIdJ = 1001, kLaw = 1002, kIntact = 1003;
  std::array<std::string_view, 4 + L::n_columns> names{};
  std::array<std::size_t, 4 + L::n_columns> law_col{};
  std::size_t count = 0;
};
template <class L>
constexpr BondLayout<L> bond_layout(int version) {
  using Lay = BondLayout<L>;
  Lay l;
  auto push = [&](std::string_view name, std::size_t c) {
    l.names[l.count] = name, l.law_col[l.count] = c, ++l.count;
  };
  push("id_i", Lay::kIdI), push("id_j", Lay::kIdJ);
  if (version < kVersionBondSections) push("law", Lay::kLaw);
  bool intact_done = false;
  for (std::size_t c = 0; c < L::n_columns; ++c) {
    if (!intact_done && L::fields[c].kind == laws::FieldKind::history)
      push("intact", Lay::kIntact), intact_done = true;
    if (L::fields[c].since_version <= version) push(L::fields[c].name, c);
  }
  if (!intact_done) push("intact", Lay::kIntact);
  return l;
}
static_assert(bond_layout<laws::ParallelBond>(kStateFileVersion).count ==
                  3 + laws::ParallelBond::n_columns,
              "the current layout holds every field");

// Pointers to the double columns between `id` and `material`, in file order, so writer and
// reader cannot disagree on it.
using ParticleArray = avec<double> Particles::*;
constexpr std::array<ParticleArray, 17> kParticleDoubles = {
    &Particles::x,        &Particles::y,          &Particles::z,
    &Particles::vx,       &Particles::vy,         &Particles::vz,
    &Particles::wx,       &Particles::wy,         &Particles::wz,
    &Particles::qw,       &Particles::qx,         &Particles::qy,
    &Particles::qz,       &Particles::radius,     &Particles::contact_radius,
    &Particles::inv_mass, &Particles::inv_inertia};
static_assert(kParticleDoubles.size() + 3 == kParticleColumns.size());


bool valid_meta_key(std::string_view key) {
  if (key.empty()) return false;
  return std::all_of(key.begin(), key.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '.' || c == '-';
  });
}

bool valid_meta_value(std::string_view value) {
  return value.find_first_of("\r\n") == std::string_view::npos;
}

// ------------------------------------------------------------------------------------------------
// Writer

// Collects output in a large buffer so the kernel sees one write per megabyte, not per number.
class Out {
 public:
  explicit Out(AtomicFile& file) : file_(file) { buf_.reserve(kFlushBytes + 4096); }
  void text(std::string_view s) { buf_.append(s); }
  void num(double v) {
    // Shortest decimal that std::from_chars parses back to the same bits (the std::to_chars
    // guarantee); this keeps the file lossless, -0 and subnormals included, and readable.
    char tmp[32];
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, v);
    buf_.append(tmp, r.ptr);
  }
  template <std::integral I>
  void num(I v) {
    char tmp[24];
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, v);
    // Through a string_view of known length: the iterator-pair append made GCC 12 warn of an
    // overlapping copy once inlined (-Wrestrict, a false positive).
    text(std::string_view(tmp, static_cast<std::size_t>(r.ptr - tmp)));
  }
  void sp() { buf_.push_back(' '); }
  void nl() {
    buf_.push_back('\n');
    if (buf_.size() >= kFlushBytes) flush();
  }
  void flush() {
    file_.write(buf_);
    buf_.clear();
  }

 private:
  static constexpr std::size_t kFlushBytes = std::size_t{1} << 20;
  AtomicFile& file_;
  std::string buf_;
};

// Rejects everything read_state would reject, before any file is created: a checkpoint that
// cannot be restarted from is only discovered when it is needed most.
void check_writable(const std::string& path, const StateFile& s) {
  auto bad = [&](const std::string& what) {
    throw std::invalid_argument(fmt::format("{}: cannot write state file: {}", path, what));
  };
  if (!std::isfinite(s.time_s)) bad(fmt::format("time_s is not finite ({})", s.time_s));
  for (const auto& [key, value] : s.meta) {
    if (!valid_meta_key(key)) bad(fmt::format("invalid metadata key '{}'", key));
    if (!valid_meta_value(value)) bad(fmt::format("metadata value of '{}' spans lines", key));
  }

  const Particles& p = s.particles;
  const std::size_t n = p.size();
  for (ParticleArray a : kParticleDoubles)
    if ((p.*a).size() != n) bad("particle arrays differ in length");
  if (p.material.size() != n || p.motion.size() != n) bad("particle arrays differ in length");
  if (n > std::numeric_limits<std::uint32_t>::max()) bad("too many particles");
  for (std::size_t k = 0; k < n; ++k) {
    for (std::size_t c = 0; c < kParticleDoubles.size(); ++c) {
      const double v = (p.*kParticleDoubles[c])[k];
      if (!std::isfinite(v))
        bad(fmt::format("particle id {} has non-finite {} ({})", p.id[k], kParticleColumns[c + 1],
                        v));
    }
    if (p.motion[k] != Motion::free && p.motion[k] != Motion::prescribed)
      bad(fmt::format("particle id {} has unknown motion {}", p.id[k],
                      static_cast<int>(p.motion[k])));
  }
  std::vector<std::int64_t> ids(p.id.begin(), p.id.end());
  std::sort(ids.begin(), ids.end());
  if (auto d = std::adjacent_find(ids.begin(), ids.end()); d != ids.end())
    bad(fmt::format("particle id {} appears twice", *d));

  auto known = [&](std::int64_t id) { return std::binary_search(ids.begin(), ids.end(), id); };
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;  // of every law
  s.bonds.for_each([&](const auto& b) {
    using L = typename std::decay_t<decltype(b)>::Law;
    const std::size_t m = b.size();
    bool sizes_ok = b.id_j.size() == m && b.intact.size() == m && b.i.size() == m &&
                    b.j.size() == m;
    for (const auto& c : b.col) sizes_ok = sizes_ok && c.size() == m;
    if (!sizes_ok) bad(fmt::format("{} bond arrays differ in length", L::name));
    for (std::size_t k = 0; k < m; ++k) {
      if (b.id_i[k] >= b.id_j[k])
        bad(fmt::format("bond ({}, {}) needs id_i < id_j", b.id_i[k], b.id_j[k]));
      if (!known(b.id_i[k]) || !known(b.id_j[k]))
        bad(fmt::format("bond ({}, {}) refers to an unknown particle id", b.id_i[k], b.id_j[k]));
      if (b.intact[k] > 1)
        bad(fmt::format("bond ({}, {}) has intact = {}, expected 0 or 1", b.id_i[k], b.id_j[k],
                        static_cast<int>(b.intact[k])));
      for (std::size_t c = 0; c < L::n_columns; ++c) {
        const double v = b.col[c][k];
        if (!std::isfinite(v) && !(L::fields[c].infinite_ok && v > 0))
          bad(fmt::format("{} bond ({}, {}) has non-finite {} ({})", L::name, b.id_i[k],
                          b.id_j[k], L::fields[c].name, v));
      }
      pairs.emplace_back(b.id_i[k], b.id_j[k]);
    }
  });
  // A pair is bonded once, by one law.
  std::sort(pairs.begin(), pairs.end());
  if (auto d = std::adjacent_find(pairs.begin(), pairs.end()); d != pairs.end())
    bad(fmt::format("bond ({}, {}) appears twice", d->first, d->second));
}

template <std::size_t N>
void write_columns(Out& out, const std::array<std::string_view, N>& columns) {
  for (std::size_t c = 0; c < N; ++c) {
    if (c > 0) out.sp();
    out.text(columns[c]);
  }
  out.nl();
}

}  // namespace

void write_state(const std::string& path, const StateFile& s) {
  check_writable(path, s);
  AtomicFile file(path);
  Out out(file);

  out.text(kMagic);
  out.sp();
  out.num(kStateFileVersion);
  out.nl();
  out.text("# flexdem state file, format in docs/file-formats.md; SI units (m, s, kg, rad, N)");
  out.nl();
  out.text("time_s ");
  out.num(s.time_s);
  out.nl();
  out.text("step ");
  out.num(s.step);
  out.nl();
  out.text(s.use_contact_radius ? "use_contact_radius 1" : "use_contact_radius 0");
  out.nl();
  for (const auto& [key, value] : s.meta) {
    out.text("meta ");
    out.text(key);
    out.sp();
    out.text(value);
    out.nl();
  }

  const Particles& p = s.particles;
  out.text("particles ");
  out.num(p.size());
  out.nl();
  write_columns(out, kParticleColumns);
  for (std::size_t k = 0; k < p.size(); ++k) {
    out.num(p.id[k]);
    for (ParticleArray a : kParticleDoubles) {
      out.sp();
      out.num((p.*a)[k]);
    }
    out.sp();
    out.num(p.material[k]);
    out.sp();
    out.num(static_cast<int>(p.motion[k]));
    out.nl();
  }

  // One section per law in registration order: the parallel bonds always (the generator's and
  // the bending test's law), every other law when it has bonds.
  s.bonds.for_each([&](const auto& b) {
    using L = typename std::decay_t<decltype(b)>::Law;
    if (BondSet::index_of<L>() > 0 && b.size() == 0) return;
    constexpr BondLayout<L> layout = bond_layout<L>(kStateFileVersion);
    out.text("bonds ");
    out.text(L::name);
    out.sp();
    out.num(b.size());
    out.nl();
    for (std::size_t c = 0; c < layout.count; ++c) {
      if (c > 0) out.sp();
      out.text(layout.names[c]);
    }
    out.nl();
    for (std::size_t k = 0; k < b.size(); ++k) {
      for (std::size_t f = 0; f < layout.count; ++f) {
        if (f > 0) out.sp();
        switch (const std::size_t c = layout.law_col[f]) {
          case BondLayout<L>::kIdI: out.num(b.id_i[k]); break;
          case BondLayout<L>::kIdJ: out.num(b.id_j[k]); break;
          case BondLayout<L>::kIntact: out.num(static_cast<int>(b.intact[k])); break;
          default: out.num(b.col[c][k]);
        }
      }
      out.nl();
    }
  });
  // An explicit end marker: a file cut exactly at a row boundary would otherwise only be caught
  // by the row counts.
  out.text("end");
  out.nl();
  out.flush();
  file.commit(/*durable=*/true);
}

// ------------------------------------------------------------------------------------------------
// Reader

namespace {

// Reads a file line by line through a large buffer (iostreams are several times slower on
// files of millions of numbers). Lines are views into the buffer, valid until the next call.
class LineReader {
 public:
  explicit LineReader(const std::string& path)
      : path_(path), file_(std::fopen(path.c_str(), "rb")), buf_(std::size_t{1} << 20) {
    if (file_ == nullptr)
      throw StateFileError(path, 0, fmt::format("cannot open: {}", std::strerror(errno)));
  }
  ~LineReader() { std::fclose(file_); }
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;

  /// Next line without its terminator ("\n" or "\r\n"); false at end of file.
  bool next(std::string_view& line) {
    for (;;) {
      const char* start = buf_.data() + begin_;
      const auto* newline = static_cast<const char*>(std::memchr(start, '\n', end_ - begin_));
      if (newline != nullptr) {
        line = std::string_view(start, static_cast<std::size_t>(newline - start));
        begin_ += line.size() + 1;
        break;
      }
      if (eof_) {
        if (begin_ == end_) return false;
        line = std::string_view(start, end_ - begin_);  // last line lacks its newline
        begin_ = end_;
        break;
      }
      refill();
    }
    ++line_no_;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    return true;
  }
  std::int64_t line_no() const { return line_no_; }

 private:
  void refill() {
    // Keep the partial line, move it to the front; grow only when one line fills the buffer.
    std::memmove(buf_.data(), buf_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
    if (end_ == buf_.size()) buf_.resize(buf_.size() * 2);
    const std::size_t got = std::fread(buf_.data() + end_, 1, buf_.size() - end_, file_);
    if (got == 0) {
      if (std::ferror(file_))
        throw StateFileError(path_, line_no_ + 1,
                             fmt::format("read error: {}", std::strerror(errno)));
      eof_ = true;
    }
    end_ += got;
  }

  const std::string& path_;
  std::FILE* file_;
  std::vector<char> buf_;
  std::size_t begin_ = 0, end_ = 0;
  bool eof_ = false;
  std::int64_t line_no_ = 0;
};

bool is_space(char c) {
  return c == ' ' || c == '\t';
}

// Splits at runs of blanks. Stores at most N tokens but returns the full count, so a row with
// too many columns is reported with its real width.
template <std::size_t N>
std::size_t split(std::string_view line, std::array<std::string_view, N>& tokens) {
  std::size_t count = 0, pos = 0;
  const std::size_t len = line.size();
  while (true) {
    while (pos < len && is_space(line[pos])) ++pos;
    if (pos == len) return count;
    const std::size_t start = pos;
    while (pos < len && !is_space(line[pos])) ++pos;
    if (count < N) tokens[count] = line.substr(start, pos - start);
    ++count;
  }
}

std::string shorten(std::string_view s) {
  // Error messages quote offending text; a runaway line should not flood the terminal.
  return s.size() <= 60 ? std::string(s) : std::string(s.substr(0, 57)) + "...";
}

class Parser {
 public:
  explicit Parser(const std::string& path) : path_(path), in_(path) {}

  [[noreturn]] void fail(const std::string& what) const { fail_at(in_.line_no(), what); }
  [[noreturn]] void fail_at(std::int64_t line, const std::string& what) const {
    throw StateFileError(path_, line, what);
  }
  [[noreturn]] void fail_eof(const std::string& expected) const {
    fail_at(in_.line_no() + 1,
            fmt::format("unexpected end of file (truncated?): expected {}", expected));
  }

  bool raw_next(std::string_view& line) { return in_.next(line); }
  /// Next line that is neither blank nor a '#' comment.
  bool next(std::string_view& line) {
    while (in_.next(line)) {
      std::size_t pos = 0;
      while (pos < line.size() && is_space(line[pos])) ++pos;
      if (pos < line.size() && line[pos] != '#') return true;
    }
    return false;
  }
  std::int64_t line_no() const { return in_.line_no(); }

  double to_double(std::string_view tok, std::string_view column, bool inf_ok = false) const {
    double v = 0;
    const auto r = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (r.ec == std::errc::result_out_of_range)
      fail(fmt::format("number '{}' in column '{}' is outside the range of a double", shorten(tok),
                       column));
    if (r.ec != std::errc() || r.ptr != tok.data() + tok.size())
      fail(fmt::format("malformed number '{}' in column '{}'", shorten(tok), column));
    if (!std::isfinite(v) && !(inf_ok && v > 0))
      fail(fmt::format("non-finite value '{}' in column '{}'{}", shorten(tok), column,
                       inf_ok ? " (only +inf is allowed here)" : ""));
    return v;
  }

  template <std::integral I>
  I to_int(std::string_view tok, std::string_view column) const {
    I v = 0;
    const auto r = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (r.ec == std::errc::result_out_of_range)
      fail(fmt::format("integer '{}' in column '{}' is out of range", shorten(tok), column));
    if (r.ec != std::errc() || r.ptr != tok.data() + tok.size())
      fail(fmt::format("malformed integer '{}' in column '{}'", shorten(tok), column));
    return v;
  }

  std::uint64_t count_line(std::string_view keyword) {
    std::string_view line;
    if (!next(line)) fail_eof(fmt::format("'{} <count>'", keyword));
    std::array<std::string_view, 2> t;
    if (split(line, t) != 2 || t[0] != keyword)
      fail(fmt::format("expected '{} <count>', found '{}'", keyword, shorten(line)));
    return to_int<std::uint64_t>(t[1], keyword);
  }

  template <std::size_t N>
  void header_row(const std::array<std::string_view, N>& columns, std::string_view section,
                  std::size_t n = N) {
    std::string_view line;
    if (!next(line)) fail_eof(fmt::format("the {} header row", section));
    std::array<std::string_view, N> t;
    if (split(line, t) != n || !std::equal(t.begin(), t.begin() + n, columns.begin())) {
      std::string expected;
      for (std::size_t c = 0; c < n; ++c) {
        if (!expected.empty()) expected += ' ';
        expected += columns[c];
      }
      fail(fmt::format("{} header row must be '{}'", section, expected));
    }
  }

 private:
  const std::string& path_;
  LineReader in_;
};

int read_magic(Parser& p) {
  std::string_view line;
  if (!p.raw_next(line))
    p.fail_at(1, fmt::format("empty file; expected first line '{} <version>'", kMagic));
  std::array<std::string_view, 2> t;
  if (split(line, t) != 2 || t[0] != kMagic)
    p.fail(fmt::format("not a flexdem state file: first line must be '{} <version>'", kMagic));
  const int version = p.to_int<int>(t[1], "version");
  if (version < 1 || version > kStateFileVersion)
    p.fail(fmt::format("unsupported state file version {} (this build reads versions 1 to {})",
                       version, kStateFileVersion));
  return version;
}

// Reads the scalar and metadata lines up to and including "particles <n>"; returns n.
std::uint64_t read_header(Parser& p, StateFile& s) {
  bool have_time = false, have_step = false, have_ucr = false;
  std::string_view line;
  for (;;) {
    if (!p.next(line)) p.fail_eof("'particles <count>'");
    if (line == "meta" || line.starts_with("meta ")) {
      // "meta <key> <value>": single spaces, the value is the verbatim rest of the line.
      const std::string_view rest = line.substr(std::min<std::size_t>(5, line.size()));
      const std::size_t space = rest.find(' ');
      const std::string_view key = rest.substr(0, space);
      const std::string_view value =
          space == std::string_view::npos ? std::string_view() : rest.substr(space + 1);
      if (!valid_meta_key(key))
        p.fail(fmt::format("invalid metadata key '{}' (allowed: A-Z a-z 0-9 _ . -)", shorten(key)));
      if (!s.meta.emplace(key, value).second)
        p.fail(fmt::format("duplicate metadata key '{}'", key));
      continue;
    }
    std::array<std::string_view, 2> t;
    const std::size_t count = split(line, t);
    auto once = [&](bool& seen) {
      if (count != 2) p.fail(fmt::format("expected '{} <value>'", t[0]));
      if (seen) p.fail(fmt::format("duplicate '{}' line", t[0]));
      seen = true;
    };
    if (t[0] == "time_s") {
      once(have_time);
      s.time_s = p.to_double(t[1], "time_s");
    } else if (t[0] == "step") {
      once(have_step);
      s.step = p.to_int<std::int64_t>(t[1], "step");
    } else if (t[0] == "use_contact_radius") {
      once(have_ucr);
      const int v = p.to_int<int>(t[1], "use_contact_radius");
      if (v != 0 && v != 1) p.fail("use_contact_radius must be 0 or 1");
      s.use_contact_radius = v == 1;
    } else if (t[0] == "particles") {
      for (auto [seen, name] : {std::pair{have_time, "time_s"}, std::pair{have_step, "step"},
                                std::pair{have_ucr, "use_contact_radius"}})
        if (!seen) p.fail(fmt::format("missing '{}' line before 'particles'", name));
      if (count != 2) p.fail("expected 'particles <count>'");
      return p.to_int<std::uint64_t>(t[1], "particles");
    } else {
      p.fail(
          fmt::format("unknown line '{}'; expected time_s, step, use_contact_radius, meta or "
                      "particles",
                      shorten(line)));
    }
  }
}

// A corrupt count must not trigger a huge allocation before the rows prove it wrong.
std::size_t reserve_hint(std::uint64_t n) {
  return static_cast<std::size_t>(std::min<std::uint64_t>(n, std::uint64_t{1} << 22));
}

// Reads the particle rows; returns (id, storage index) sorted by id for resolving bond ids.
std::vector<std::pair<std::int64_t, std::uint32_t>> read_particles(Parser& p, std::uint64_t n,
                                                                   Particles& out) {
  if (n > std::numeric_limits<std::uint32_t>::max())
    p.fail(fmt::format("{} particles exceed the 2^32 - 1 supported", n));
  p.header_row(kParticleColumns, "particle");
  out.reserve(reserve_hint(n));
  std::vector<std::int64_t> row_line;
  row_line.reserve(reserve_hint(n));
  std::array<std::string_view, kParticleColumns.size()> t;
  std::string_view line;
  for (std::uint64_t k = 0; k < n; ++k) {
    if (!p.next(line)) p.fail_eof(fmt::format("{} particle rows, found {}", n, k));
    const std::size_t count = split(line, t);
    if (count != t.size())
      p.fail(fmt::format("particle row has {} columns, expected {}", count, t.size()));
    out.id.push_back(p.to_int<std::int64_t>(t[0], kParticleColumns[0]));
    for (std::size_t c = 0; c < kParticleDoubles.size(); ++c)
      (out.*kParticleDoubles[c]).push_back(p.to_double(t[c + 1], kParticleColumns[c + 1]));
    out.material.push_back(p.to_int<std::uint16_t>(t[18], kParticleColumns[18]));
    const auto motion = p.to_int<std::uint8_t>(t[19], kParticleColumns[19]);
    if (motion > 1)
      p.fail(fmt::format("motion must be 0 (free) or 1 (prescribed), found {}",
                         static_cast<int>(motion)));
    out.motion.push_back(static_cast<Motion>(motion));
    row_line.push_back(p.line_no());
  }
  // Forces and torques are recomputed by the first step; start them at zero.
  for (auto* a : {&out.fx, &out.fy, &out.fz, &out.tx, &out.ty, &out.tz}) a->assign(n, 0.0);

  std::vector<std::pair<std::int64_t, std::uint32_t>> by_id(n);
  for (std::uint32_t k = 0; k < n; ++k) by_id[k] = {out.id[k], k};
  std::sort(by_id.begin(), by_id.end());
  for (std::size_t k = 1; k < by_id.size(); ++k)
    if (by_id[k].first == by_id[k - 1].first)
      p.fail_at(row_line[by_id[k].second],
                fmt::format("duplicate particle id {} (first on line {})", by_id[k].first,
                            row_line[by_id[k - 1].second]));
  return by_id;
}

template <class L>
void read_bonds(Parser& p, int version, std::uint64_t m,
                const std::vector<std::pair<std::int64_t, std::uint32_t>>& by_id,
                BondTable<L>& out) {
  using Lay = BondLayout<L>;
  const Lay layout = bond_layout<L>(version);
  p.header_row(layout.names, fmt::format("{} bond", L::name), layout.count);
  for (auto* v : {&out.id_i, &out.id_j}) v->reserve(reserve_hint(m));
  std::vector<std::int64_t> row_line;
  row_line.reserve(reserve_hint(m));
  auto index_of = [&](std::int64_t id) {
    const auto it = std::lower_bound(by_id.begin(), by_id.end(), std::pair{id, std::uint32_t{0}});
    if (it == by_id.end() || it->first != id)
      p.fail(fmt::format("bond refers to unknown particle id {}", id));
    return it->second;
  };
  // Columns this version lacks hold their absent value.
  std::array<bool, L::n_columns> present{};
  for (std::size_t f = 0; f < layout.count; ++f)
    if (layout.law_col[f] < L::n_columns) present[layout.law_col[f]] = true;
  std::array<std::string_view, layout.names.size()> t;
  std::string_view line;
  for (std::uint64_t k = 0; k < m; ++k) {
    if (!p.next(line)) p.fail_eof(fmt::format("{} {} bond rows, found {}", m, L::name, k));
    const std::size_t count = split(line, t);
    if (count != layout.count)
      p.fail(fmt::format("bond row has {} columns, expected {}", count, layout.count));
    std::int64_t id_i = 0, id_j = 0;
    for (std::size_t f = 0; f < layout.count; ++f) {
      const std::size_t c = layout.law_col[f];
      const std::string_view name = layout.names[f];
      switch (c) {
        case Lay::kIdI: id_i = p.to_int<std::int64_t>(t[f], name); break;
        case Lay::kIdJ: id_j = p.to_int<std::int64_t>(t[f], name); break;
        case Lay::kLaw: {  // versions 1 and 2: the parallel bond was law 0, the only one
          const auto law = p.to_int<std::uint8_t>(t[f], name);
          if (law != 0)
            p.fail(fmt::format("unknown bond law {} (0 = parallel)", static_cast<int>(law)));
          break;
        }
        case Lay::kIntact: {
          const auto intact = p.to_int<std::uint8_t>(t[f], name);
          if (intact > 1)
            p.fail(fmt::format("intact must be 0 or 1, found {}", static_cast<int>(intact)));
          out.intact.push_back(intact);
          break;
        }
        default: out.col[c].push_back(p.to_double(t[f], name, L::fields[c].infinite_ok));
      }
    }
    if (id_i >= id_j) p.fail(fmt::format("bond needs id_i < id_j, found {} >= {}", id_i, id_j));
    for (std::size_t c = 0; c < L::n_columns; ++c)
      if (!present[c]) out.col[c].push_back(L::fields[c].absent_value);
    out.id_i.push_back(id_i);
    out.id_j.push_back(id_j);
    out.i.push_back(index_of(id_i));
    out.j.push_back(index_of(id_j));
    row_line.push_back(p.line_no());
  }

  // A pair bonded twice would double its stiffness silently; name both lines.
  std::vector<std::size_t> order(m);
  std::iota(order.begin(), order.end(), std::size_t{0});
  auto key = [&](std::size_t k) { return std::pair{out.id_i[k], out.id_j[k]}; };
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return key(a) != key(b) ? key(a) < key(b) : a < b;
  });
  for (std::size_t k = 1; k < order.size(); ++k)
    if (key(order[k]) == key(order[k - 1]))
      p.fail_at(row_line[order[k]],
                fmt::format("duplicate bond ({}, {}) (first on line {})", out.id_i[order[k]],
                            out.id_j[order[k]], row_line[order[k - 1]]));
  out.sort_by_ids();
}

}  // namespace

StateFile read_state(const std::string& path) {
  Parser p(path);
  StateFile s;
  const int version = read_magic(p);
  const std::uint64_t n = read_header(p, s);
  const auto by_id = read_particles(p, n, s.particles);
  std::string_view line;
  std::array<std::string_view, 3> t;
  if (version < kVersionBondSections) {
    read_bonds(p, version, p.count_line("bonds"), by_id, s.bonds.parallel());
    if (!p.next(line)) p.fail_eof("'end'");
    if (split(line, t) != 1 || t[0] != "end")
      p.fail(fmt::format("expected 'end' after the bond rows, found '{}'", shorten(line)));
  } else {
    // Sections 'bonds <law> <count>', each law at most once, then 'end'.
    std::array<bool, BondSet::n_laws> seen{};
    for (;;) {
      if (!p.next(line)) p.fail_eof("'bonds <law> <count>' or 'end'");
      const std::size_t nt = split(line, t);
      if (nt == 1 && t[0] == "end") break;
      if (nt != 3 || t[0] != "bonds")
        p.fail(fmt::format("expected 'bonds <law> <count>' or 'end', found '{}'", shorten(line)));
      // Copied: reading the rows moves the line buffer that t points into.
      const std::string law(t[1]);
      const std::string_view count_text = t[2];
      const std::uint64_t count = p.to_int<std::uint64_t>(count_text, "bond count");
      bool known = false;
      std::string names;
      std::size_t index = 0;
      s.bonds.for_each([&](auto& b) {
        using L = typename std::decay_t<decltype(b)>::Law;
        names += names.empty() ? "" : ", ";
        names += L::name;
        const std::size_t me = index++;
        if (law != L::name) return;
        known = true;
        if (seen[me]) p.fail(fmt::format("a second section of {} bonds", L::name));
        seen[me] = true;
        read_bonds(p, version, count, by_id, b);
      });
      if (!known) p.fail(fmt::format("unknown bond law '{}' (this build knows {})", law, names));
    }
    // A pair bonded by two laws would carry both silently.
    std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
    s.bonds.for_each([&](const auto& b) {
      for (std::size_t k = 0; k < b.size(); ++k) pairs.emplace_back(b.id_i[k], b.id_j[k]);
    });
    std::sort(pairs.begin(), pairs.end());
    if (auto d = std::adjacent_find(pairs.begin(), pairs.end()); d != pairs.end())
      p.fail(fmt::format("bond ({}, {}) appears under two laws", d->first, d->second));
  }
  if (p.next(line)) p.fail("unexpected content after 'end'");
  return s;
}

}  // namespace flexdem::io
