#include "io/vtk.hpp"

#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <set>
#include <span>
#include <stdexcept>
#include <string_view>
#include <type_traits>

#include <fmt/format.h>

#include "io/state_file.hpp"  // AtomicFile

namespace flexdem::io {
namespace {

// ---- encoding ----

constexpr std::string_view kByteOrder =
    std::endian::native == std::endian::little ? "LittleEndian" : "BigEndian";

// Base64 over a byte stream fed in pieces. VTK's reader expects the UInt64 byte-count header
// and the data as one continuous base64 stream for uncompressed inline arrays (that is how VTK's
// own writer does it), so the header's bytes must not be padded on their own.
class Base64 {
 public:
  explicit Base64(std::string& out) : out_(out) {}
  void feed(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    std::size_t k = 0;
    while (pending_ > 0 && pending_ < 3 && k < n) carry_[pending_++] = p[k++];
    if (pending_ == 3) {
      emit(carry_[0], carry_[1], carry_[2], 4);
      pending_ = 0;
    }
    for (; k + 3 <= n; k += 3) emit(p[k], p[k + 1], p[k + 2], 4);
    while (k < n) carry_[pending_++] = p[k++];
  }
  void finish() {
    if (pending_ == 0) return;
    if (pending_ == 1) carry_[1] = 0;
    carry_[2] = 0;
    emit(carry_[0], carry_[1], carry_[2], pending_ + 1);
    for (std::size_t k = pending_ + 1; k < 4; ++k) out_.push_back('=');
    pending_ = 0;
  }

 private:
  void emit(unsigned a, unsigned b, unsigned c, std::size_t chars) {
    static constexpr char kAlphabet[] =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const unsigned v = (a << 16) | (b << 8) | c;
    const char quad[4] = {kAlphabet[(v >> 18) & 63], kAlphabet[(v >> 12) & 63],
                          kAlphabet[(v >> 6) & 63], kAlphabet[v & 63]};
    out_.append(quad, chars);
  }
  std::string& out_;
  unsigned char carry_[3] = {0, 0, 0};
  std::size_t pending_ = 0;
};

// The file as it is made: the XML and base64 text go out in pieces of kFlush bytes, so that a
// snapshot never holds its whole text in memory (the bond file of a 10^6-sphere beam is 1.1 GB,
// and it was the bending test's memory peak at its first snapshot).
class Sink {
 public:
  explicit Sink(const std::string& path) : file_(path) {}
  Sink& operator+=(std::string_view s) {
    buf_ += s;
    flush_if_full();
    return *this;
  }
  std::string& buffer() { return buf_; }
  void flush_if_full() {
    if (buf_.size() >= kFlush) flush();
  }
  /// Writes what is left and renames the file into place (no fsync: snapshots are rewritten
  /// often and are not needed for a restart).
  void commit() {
    flush();
    file_.commit(/*durable=*/false);
  }

 private:
  static constexpr std::size_t kFlush = std::size_t{4} << 20;
  void flush() {
    file_.write(buf_);
    buf_.clear();
  }
  std::string buf_;
  AtomicFile file_;
};

template <class T>
constexpr std::string_view vtk_type() {
  if constexpr (std::is_same_v<T, double>) return "Float64";
  if constexpr (std::is_same_v<T, std::int64_t>) return "Int64";
  if constexpr (std::is_same_v<T, std::uint8_t>) return "UInt8";
}

std::string xml_escape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out.push_back(c);
    }
  }
  return out;
}

// Appends one <DataArray> with `components` values per tuple, base64 inline binary.
template <class T>
void data_array(Sink& xml, std::string_view name, int components, std::span<const T> v) {
  xml += fmt::format(
      "        <DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"binary\">\n"
      "          ",
      vtk_type<T>(), xml_escape(name), components);
  const std::uint64_t bytes = v.size() * sizeof(T);
  Base64 b64(xml.buffer());
  b64.feed(&bytes, sizeof bytes);
  // In pieces, each flushed: the text stays one base64 stream (Base64 carries the bytes of an
  // incomplete triple over to the next piece).
  constexpr std::size_t kPiece = std::size_t{3} << 20;
  const auto* data = reinterpret_cast<const unsigned char*>(v.data());
  for (std::size_t at = 0; at < bytes; at += kPiece) {
    b64.feed(data + at, std::min<std::size_t>(kPiece, bytes - at));
    xml.flush_if_full();
  }
  b64.finish();
  xml += "\n        </DataArray>\n";
}

template <class A>
void data_array(Sink& xml, std::string_view name, const A& v) {
  data_array(xml, name, 1, std::span<const typename A::value_type>(v.data(), v.size()));
}

// Interleaves struct-of-arrays components into the tuple-major layout VTK stores.
template <class A>
std::vector<double> interleave(const A& a, const A& b, const A& c) {
  std::vector<double> out(3 * a.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    out[3 * k] = a[k];
    out[3 * k + 1] = b[k];
    out[3 * k + 2] = c[k];
  }
  return out;
}

void vector_array(Sink& xml, std::string_view name, const std::vector<double>& v) {
  data_array(xml, name, 3, std::span<const double>(v));
}

// Checks extra fields up front, so a bad field never leaves a half-built file and the message
// names the field rather than some later symptom.
void check_extra(const std::string& path, const std::vector<Field>& extra, std::size_t n,
                 std::string_view per, std::set<std::string> names) {
  for (const Field& f : extra) {
    if (f.name.empty())
      throw std::invalid_argument(fmt::format("{}: extra field without a name", path));
    if (!names.insert(f.name).second)
      throw std::invalid_argument(
          fmt::format("{}: extra field '{}' duplicates another array name", path, f.name));
    if (f.components < 1)
      throw std::invalid_argument(
          fmt::format("{}: extra field '{}' has {} components", path, f.name, f.components));
    if (f.values.size() != n * static_cast<std::size_t>(f.components))
      throw std::invalid_argument(
          fmt::format("{}: extra field '{}' has {} values, expected {} {}s x {} components", path,
                      f.name, f.values.size(), n, per, f.components));
  }
}

void extra_arrays(Sink& xml, const std::vector<Field>& extra) {
  for (const Field& f : extra)
    data_array(xml, f.name, f.components, std::span<const double>(f.values));
}

void file_head(Sink& xml, std::string_view type) {
  xml += fmt::format(
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"{}\" version=\"1.0\" byte_order=\"{}\" header_type=\"UInt64\">\n",
      type, kByteOrder);
}

void points(Sink& xml, const Particles& p) {
  xml += "      <Points>\n";
  vector_array(xml, "Points", interleave(p.x, p.y, p.z));
  xml += "      </Points>\n";
}

// A cell block (Verts or Lines) with `per_cell` consecutive point indices per cell.
void cells(Sink& xml, std::string_view tag, const std::vector<std::int64_t>& connectivity,
           std::size_t per_cell) {
  std::vector<std::int64_t> offsets(per_cell == 0 ? 0 : connectivity.size() / per_cell);
  for (std::size_t k = 0; k < offsets.size(); ++k)
    offsets[k] = static_cast<std::int64_t>((k + 1) * per_cell);
  xml += fmt::format("      <{}>\n", tag);
  data_array(xml, "connectivity", connectivity);
  data_array(xml, "offsets", offsets);
  xml += fmt::format("      </{}>\n", tag);
}

// A small file in one piece (the .pvd collections).
void write_file(const std::string& path, std::string_view content) {
  AtomicFile file(path);
  file.write(content);
  // Snapshots are rewritten often and are not needed for a restart: skip the fsync.
  file.commit(/*durable=*/false);
}

}  // namespace

void write_particles_vtp(const std::string& path, const Particles& p,
                         const std::vector<Field>& extra) {
  const std::size_t n = p.size();
  check_extra(path, extra, n, "particle",
              {"id", "radius", "velocity", "angular_velocity", "force"});

  Sink xml(path);
  file_head(xml, "PolyData");
  xml += fmt::format(
      "  <PolyData>\n"
      "    <Piece NumberOfPoints=\"{0}\" NumberOfVerts=\"{0}\" NumberOfLines=\"0\" "
      "NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
      "      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n",
      n);
  data_array(xml, "id", p.id);
  data_array(xml, "radius", p.radius);
  vector_array(xml, "velocity", interleave(p.vx, p.vy, p.vz));
  vector_array(xml, "angular_velocity", interleave(p.wx, p.wy, p.wz));
  vector_array(xml, "force", interleave(p.fx, p.fy, p.fz));
  extra_arrays(xml, extra);
  xml += "      </PointData>\n";
  points(xml, p);
  std::vector<std::int64_t> verts(n);
  for (std::size_t k = 0; k < n; ++k) verts[k] = static_cast<std::int64_t>(k);
  cells(xml, "Verts", verts, 1);
  xml += "    </Piece>\n  </PolyData>\n</VTKFile>\n";
  xml.commit();
}

namespace {
/// One cell array of the bond file: `components` values per bond, over the bonds of every
/// table (NaN for the bonds of a law that lacks it).
struct BondArray {
  std::string name;
  int components;
  std::vector<double> v;
};
}  // namespace

void write_bonds_vtp(const std::string& path, const Particles& p, const BondSet& set,
                     const std::vector<Field>& extra) {
  const std::size_t n = p.size(), m = set.size();
  check_extra(path, extra, m, "bond",
              {"id_i", "id_j", "law", "tension", "normal_force_N", "shear_force",
               "twisting_moment", "bending_moment", "bond_radius", "intact"});
  std::vector<std::int64_t> id_i, id_j, lines;
  std::vector<std::uint8_t> law, intact;
  id_i.reserve(m), id_j.reserve(m), law.reserve(m), intact.reserve(m), lines.reserve(2 * m);
  std::vector<BondArray> arrays;
  std::size_t tables_used = 0, row0 = 0;
  set.for_each([&](const auto& b) {
    using L = typename std::decay_t<decltype(b)>::Law;
    const std::size_t mb = b.size();
    tables_used += mb > 0;
    for (std::size_t k = 0; k < mb; ++k) {
      if (b.i[k] >= n || b.j[k] >= n)
        throw std::invalid_argument(
            fmt::format("{}: bond ({}, {}) has storage index beyond the {} particles", path,
                        b.id_i[k], b.id_j[k], n));
      id_i.push_back(b.id_i[k]), id_j.push_back(b.id_j[k]), intact.push_back(b.intact[k]);
      law.push_back(static_cast<std::uint8_t>(BondSet::index_of<L>()));
      lines.push_back(b.i[k]), lines.push_back(b.j[k]);
    }
    auto array = [&](std::string_view name, int comps) -> BondArray& {
      for (BondArray& a : arrays)
        if (a.name == name && a.components == comps) return a;
      arrays.push_back({std::string(name), comps,
                        std::vector<double>(static_cast<std::size_t>(comps) * m,
                                            std::numeric_limits<double>::quiet_NaN())});
      return arrays.back();
    };
    // The law's columns that have a VTK name, in field order; three consecutive fields with the
    // same name form one vector array.
    const auto& fields = L::fields;
    for (std::size_t c = 0; c < fields.size();) {
      const std::string_view name = fields[c].vtk;
      if (name.empty()) {
        ++c;
        continue;
      }
      if (c + 2 < fields.size() && fields[c + 1].vtk == name && fields[c + 2].vtk == name) {
        BondArray& a = array(name, 3);
        for (std::size_t k = 0; k < mb; ++k)
          for (std::size_t q = 0; q < 3; ++q) a.v[3 * (row0 + k) + q] = b.col[c + q][k];
        c += 3;
      } else {
        BondArray& a = array(name, 1);
        for (std::size_t k = 0; k < mb; ++k) a.v[row0 + k] = b.col[c][k];
        ++c;
      }
      if (name == "tension") {  // and the compressive-positive normal force, -T, right after it
        BondArray& f = array("normal_force_N", 1);
        for (std::size_t k = 0; k < mb; ++k) f.v[row0 + k] = -b.col[c - 1][k];
      }
    }
    row0 += mb;
  });

  Sink xml(path);
  file_head(xml, "PolyData");
  xml += fmt::format(
      "  <PolyData>\n"
      "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"{}\" "
      "NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
      "      <PointData>\n",
      n, m);
  data_array(xml, "id", p.id);
  xml += "      </PointData>\n      <CellData Scalars=\"normal_force_N\">\n";
  data_array(xml, "id_i", id_i);
  data_array(xml, "id_j", id_j);
  // With bonds of several laws, which law (its place in core/bond_laws.hpp: 0 = parallel).
  if (tables_used > 1) data_array(xml, "law", law);
  for (const BondArray& a : arrays)
    data_array(xml, a.name, a.components, std::span<const double>(a.v));
  data_array(xml, "intact", intact);
  extra_arrays(xml, extra);
  xml += "      </CellData>\n";
  points(xml, p);
  cells(xml, "Lines", lines, 2);
  xml += "    </Piece>\n  </PolyData>\n</VTKFile>\n";
  xml.commit();
}

void write_pvd(const std::string& path, const std::vector<PvdEntry>& entries) {
  std::string xml =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"Collection\" version=\"0.1\">\n"
      "  <Collection>\n";
  for (const PvdEntry& e : entries) {
    if (!std::isfinite(e.time_s))
      throw std::invalid_argument(
          fmt::format("{}: non-finite time {} for '{}'", path, e.time_s, e.file));
    // Shortest round-trip decimal: ParaView's time slider shows the exact simulated time.
    char t[32];
    const auto r = std::to_chars(t, t + sizeof t, e.time_s);
    xml +=
        fmt::format("    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>\n",
                    std::string_view(t, static_cast<std::size_t>(r.ptr - t)), xml_escape(e.file));
  }
  xml += "  </Collection>\n</VTKFile>\n";
  write_file(path, xml);
}

}  // namespace flexdem::io
