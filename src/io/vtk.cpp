#include "io/vtk.hpp"

#include <algorithm>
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

// As data_array, for an array of `items` items of `per_item` values each, made piece by piece:
// fill(first, count, out) writes the values of items [first, first + count) to out. The text is
// the same as data_array's over the whole array (one base64 stream), without the whole array in
// memory. An item is a tuple (per_item = components) or, for the bond connectivity, a cell.
template <class T, class Fill>
void data_array_made(Sink& xml, std::string_view name, int components, std::size_t items,
                     std::size_t per_item, Fill&& fill) {
  xml += fmt::format(
      "        <DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"binary\">\n"
      "          ",
      vtk_type<T>(), xml_escape(name), components);
  const std::uint64_t bytes = items * per_item * sizeof(T);
  Base64 b64(xml.buffer());
  b64.feed(&bytes, sizeof bytes);
  const std::size_t piece_items =
      std::max<std::size_t>(1, (std::size_t{3} << 20) / (per_item * sizeof(T)));
  std::vector<T> piece(std::min(items, piece_items) * per_item);
  for (std::size_t first = 0; first < items; first += piece_items) {
    const std::size_t count = std::min(piece_items, items - first);
    fill(first, count, piece.data());
    b64.feed(piece.data(), count * per_item * sizeof(T));
    xml.flush_if_full();
  }
  b64.finish();
  xml += "\n        </DataArray>\n";
}

template <class A>
void data_array(Sink& xml, std::string_view name, const A& v) {
  data_array(xml, name, 1, std::span<const typename A::value_type>(v.data(), v.size()));
}

// A vector array from struct-of-arrays components, interleaved piece by piece into the
// tuple-major layout VTK stores.
template <class A>
void vector_array(Sink& xml, std::string_view name, const A& a, const A& b, const A& c) {
  data_array_made<double>(xml, name, 3, a.size(), 3,
                          [&](std::size_t first, std::size_t count, double* out) {
                            for (std::size_t k = 0; k < count; ++k) {
                              out[3 * k] = a[first + k];
                              out[3 * k + 1] = b[first + k];
                              out[3 * k + 2] = c[first + k];
                            }
                          });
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
  vector_array(xml, "Points", p.x, p.y, p.z);
  xml += "      </Points>\n";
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
  vector_array(xml, "velocity", p.vx, p.vy, p.vz);
  vector_array(xml, "angular_velocity", p.wx, p.wy, p.wz);
  vector_array(xml, "force", p.fx, p.fy, p.fz);
  extra_arrays(xml, extra);
  xml += "      </PointData>\n";
  points(xml, p);
  // One vertex cell per particle: connectivity k, offset k + 1.
  xml += "      <Verts>\n";
  data_array_made<std::int64_t>(xml, "connectivity", 1, n, 1,
                                [](std::size_t first, std::size_t count, std::int64_t* out) {
                                  for (std::size_t k = 0; k < count; ++k)
                                    out[k] = static_cast<std::int64_t>(first + k);
                                });
  data_array_made<std::int64_t>(xml, "offsets", 1, n, 1,
                                [](std::size_t first, std::size_t count, std::int64_t* out) {
                                  for (std::size_t k = 0; k < count; ++k)
                                    out[k] = static_cast<std::int64_t>(first + k + 1);
                                });
  xml += "      </Verts>\n";
  xml += "    </Piece>\n  </PolyData>\n</VTKFile>\n";
  xml.commit();
}

namespace {
/// One cell array of a law's bond table that the bond file shows: VTK name, components per
/// bond, the first of its `components` consecutive columns, and whether the values are negated
/// (the compressive-positive normal force, -T, shown next to the tension).
struct BondColumn {
  std::string_view name;
  int components;
  std::size_t column;
  bool negate;
};

// The law's columns that have a VTK name, in field order; three consecutive fields with the
// same name form one vector array, and "tension" is followed by its negation "normal_force_N".
template <class L>
std::vector<BondColumn> bond_columns() {
  std::vector<BondColumn> out;
  const auto& fields = L::fields;
  for (std::size_t c = 0; c < fields.size();) {
    const std::string_view name = fields[c].vtk;
    if (name.empty()) {
      ++c;
      continue;
    }
    if (c + 2 < fields.size() && fields[c + 1].vtk == name && fields[c + 2].vtk == name) {
      out.push_back({name, 3, c, false});
      c += 3;
    } else {
      out.push_back({name, 1, c, false});
      ++c;
    }
    if (name == "tension") out.push_back({"normal_force_N", 1, c - 1, true});
  }
  return out;
}

/// Calls fn(table, k_begin, k_end, at) for each law table that holds rows of [r0, r1) of the
/// bond file (the tables' rows one after the other, in for_each order); `at` is the place of
/// row k_begin counted from r0.
template <class Fn>
void for_bond_rows(const BondSet& set, std::size_t r0, std::size_t r1, Fn&& fn) {
  std::size_t base = 0;
  set.for_each([&](const auto& b) {
    const std::size_t lo = std::max(r0, base), hi = std::min(r1, base + b.size());
    if (lo < hi) fn(b, lo - base, hi - base, lo - r0);
    base += b.size();
  });
}
}  // namespace

void write_bonds_vtp(const std::string& path, const Particles& p, const BondSet& set,
                     const std::vector<Field>& extra) {
  const std::size_t n = p.size(), m = set.size();
  check_extra(path, extra, m, "bond",
              {"id_i", "id_j", "law", "tension", "normal_force_N", "shear_force",
               "twisting_moment", "bending_moment", "bond_radius", "intact"});
  // The file is written while its arrays are made, piece by piece (data_array_made), so no
  // bond-sized copy is held: at 10^6 spheres those copies were 383 MB at the bending test's
  // first snapshot. Everything that can fail is checked first.
  std::size_t tables_used = 0;
  std::vector<std::pair<std::string_view, int>> arrays;  // (name, components), first use order
  set.for_each([&](const auto& b) {
    using L = typename std::decay_t<decltype(b)>::Law;
    tables_used += b.size() > 0;
    for (std::size_t k = 0; k < b.size(); ++k)
      if (b.i[k] >= n || b.j[k] >= n)
        throw std::invalid_argument(
            fmt::format("{}: bond ({}, {}) has storage index beyond the {} particles", path,
                        b.id_i[k], b.id_j[k], n));
    for (const BondColumn& c : bond_columns<L>())
      if (std::find(arrays.begin(), arrays.end(), std::pair{c.name, c.components}) ==
          arrays.end())
        arrays.emplace_back(c.name, c.components);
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
  // Per-bond values of one table column, over rows [r0, r0 + count).
  auto per_bond = [&](auto get) {
    return [&set, get](std::size_t r0, std::size_t count, auto* out) {
      for_bond_rows(set, r0, r0 + count, [&](const auto& b, std::size_t k0, std::size_t k1,
                                             std::size_t at) {
        for (std::size_t k = k0; k < k1; ++k) out[at + k - k0] = get(b, k);
      });
    };
  };
  data_array_made<std::int64_t>(xml, "id_i", 1, m, 1,
                                per_bond([](const auto& b, std::size_t k) { return b.id_i[k]; }));
  data_array_made<std::int64_t>(xml, "id_j", 1, m, 1,
                                per_bond([](const auto& b, std::size_t k) { return b.id_j[k]; }));
  // With bonds of several laws, which law (its place in core/bond_laws.hpp: 0 = parallel).
  if (tables_used > 1)
    data_array_made<std::uint8_t>(xml, "law", 1, m, 1, per_bond([](const auto& b, std::size_t) {
                                    using L = typename std::decay_t<decltype(b)>::Law;
                                    return static_cast<std::uint8_t>(BondSet::index_of<L>());
                                  }));
  for (const auto& [name, comps] : arrays)
    data_array_made<double>(
        xml, name, comps, m, static_cast<std::size_t>(comps), [&](std::size_t r0, std::size_t count, double* out) {
          for_bond_rows(set, r0, r0 + count, [&](const auto& b, std::size_t k0, std::size_t k1,
                                                 std::size_t at) {
            using L = typename std::decay_t<decltype(b)>::Law;
            double* o = out + static_cast<std::size_t>(comps) * at;
            const std::size_t rows = k1 - k0, vals = static_cast<std::size_t>(comps) * rows;
            const auto cols = bond_columns<L>();
            const auto c = std::find_if(cols.begin(), cols.end(), [&](const BondColumn& x) {
              return x.name == name && x.components == comps;
            });
            if (c == cols.end()) {  // a law that lacks the array: NaN for its bonds
              std::fill(o, o + vals, std::numeric_limits<double>::quiet_NaN());
              return;
            }
            for (std::size_t k = 0; k < rows; ++k)
              for (int q = 0; q < comps; ++q)
                o[static_cast<std::size_t>(comps) * k + static_cast<std::size_t>(q)] =
                    c->negate ? -b.col[c->column][k0 + k]
                              : b.col[c->column + static_cast<std::size_t>(q)][k0 + k];
          });
        });
  data_array_made<std::uint8_t>(
      xml, "intact", 1, m, 1, per_bond([](const auto& b, std::size_t k) { return b.intact[k]; }));
  extra_arrays(xml, extra);
  xml += "      </CellData>\n";
  points(xml, p);
  xml += "      <Lines>\n";
  // Two point indices per line; filled per bond.
  data_array_made<std::int64_t>(
      xml, "connectivity", 1, m, 2, [&](std::size_t r0, std::size_t count, std::int64_t* out) {
        for_bond_rows(set, r0, r0 + count, [&](const auto& b, std::size_t k0, std::size_t k1,
                                               std::size_t at) {
          for (std::size_t k = k0; k < k1; ++k) {
            out[2 * (at + k - k0)] = static_cast<std::int64_t>(b.i[k]);
            out[2 * (at + k - k0) + 1] = static_cast<std::int64_t>(b.j[k]);
          }
        });
      });
  data_array_made<std::int64_t>(xml, "offsets", 1, m, 1,
                                [](std::size_t r0, std::size_t count, std::int64_t* out) {
                                  for (std::size_t k = 0; k < count; ++k)
                                    out[k] = static_cast<std::int64_t>(2 * (r0 + k + 1));
                                });
  xml += "      </Lines>\n";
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
