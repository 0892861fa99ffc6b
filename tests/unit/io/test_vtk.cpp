#include "io/vtk.hpp"

#include <utility>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#ifndef FLEXDEM_SOURCE_DIR
#error "FLEXDEM_SOURCE_DIR must name the source tree (for tests/unit/io/read_vtk.py)"
#endif

namespace flexdem::io {
namespace {

namespace fs = std::filesystem;

class VtkTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("flexdem_vtk_") + info->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);  // keep the files of a failure for inspection
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

// Five particles with distinct, non-round values so a permuted or truncated array shows.
Particles sample_particles(double shift) {
  Particles p;
  const std::int64_t ids[] = {7, std::numeric_limits<std::int64_t>::max(), -3, 1, 1000};
  for (int k = 0; k < 5; ++k) {
    const double s = k + shift;
    const std::size_t i = p.add(ids[k], {0.1 * s, -0.2 * s + 1e-17, 1.0 / (s + 3)}, 1e-3 * (s + 1),
                                1.1e-3 * (s + 1), 2500);
    p.set_vel(i, {s, -s, 1e-300});
    p.set_omega(i, {0.5 * s, 0.25, -0.125});
    p.fx[i] = 3.0 / (s + 7), p.fy[i] = -1.0, p.fz[i] = s * s;
  }
  return p;
}

// A bond set of the parallel bonds b alone (the writer takes every law's table).
BondSet as_set(Bonds b) {
  BondSet set;
  set.parallel() = std::move(b);
  return set;
}

Bonds sample_bonds(const Particles& p) {
  Bonds b;
  const std::uint32_t pairs[][2] = {{0, 1}, {1, 2}, {2, 3}, {0, 4}};
  for (const auto& ij : pairs)
    b.add(p.id[ij[0]], p.id[ij[1]], ij[0], ij[1], 1e9, 4e8, 4e-4 + ij[0] * 1e-5, 1e3, 1, 0, 0);
  b.col[Bonds::Law::col_tension] = {1.25, -3.5, 0.0, 1e-12};
  b.col[Bonds::Law::col_fsx] = {1, 2, 3, 4};
  b.col[Bonds::Law::col_fsy] = {-1, -2, -3, -4};
  b.col[Bonds::Law::col_fsz] = {0.5, 0.25, 0.125, 1.0 / 3};
  b.intact = {1, 0, 1, 1};
  b.sort_by_ids();
  return b;
}

// JSON of exact values: fmt's "{}" prints the shortest round-trip decimal, which Python's json
// parses back to the same double.
template <class A>
std::string json_list(const A& values) {
  std::string out = "[";
  for (std::size_t k = 0; k < values.size(); ++k)
    out += fmt::format("{}{}", k ? ", " : "", +values[k]);
  return out + "]";
}

template <class A>
std::string json_vec3(const A& a, const A& b, const A& c) {
  std::vector<double> v;
  for (std::size_t k = 0; k < a.size(); ++k) v.insert(v.end(), {a[k], b[k], c[k]});
  return json_list(v);
}

std::string json_field(const Field& f) {
  return fmt::format("\"{}\": {{\"components\": {}, \"values\": {}}}", f.name, f.components,
                     json_list(f.values));
}

TEST_F(VtkTest, particles_bonds_and_pvd_read_back_in_vtk_with_exact_values) {
  const Particles p0 = sample_particles(0.0), p1 = sample_particles(0.5);
  const Bonds b = sample_bonds(p0);
  Field stress{"stress", 6, {}};
  for (int k = 0; k < 30; ++k) stress.values.push_back(k * 1e5 - 0.1);
  Field damage{"damage", 1, {0.0, 0.5, 1.0, 0.25}};

  write_particles_vtp(path("particles_0.vtp"), p0, {stress});
  write_particles_vtp(path("particles_1.vtp"), p1, {stress});
  write_bonds_vtp(path("bonds_0.vtp"), p0, as_set(b), {damage});
  write_particles_vtp(path("empty_particles.vtp"), Particles{});
  write_bonds_vtp(path("empty_bonds.vtp"), Particles{}, as_set(Bonds{}));
  const std::vector<PvdEntry> series = {{0.0, "particles_0.vtp"}, {1.5e-3, "particles_1.vtp"}};
  write_pvd(path("particles.pvd"), series);

  std::vector<std::int64_t> lines;
  for (std::size_t k = 0; k < b.size(); ++k) lines.insert(lines.end(), {b.i[k], b.j[k]});
  std::vector<double> normal_force;
  for (double t : b.col[Bonds::Law::col_tension]) normal_force.push_back(-t);
  std::vector<double> times;
  std::string files;
  for (const auto& e : series) {
    times.push_back(e.time_s);
    files += fmt::format("{}\"{}\"", files.empty() ? "" : ", ", e.file);
  }

  std::ofstream json(path("expected.json"));
  json << "{\n"
       << "\"particles\": {\"file\": \"particles_0.vtp\", \"n\": " << p0.size()
       << ", \"points\": " << json_vec3(p0.x, p0.y, p0.z) << ",\n  \"point_data\": {"
       << "\"id\": {\"components\": 1, \"values\": " << json_list(p0.id) << "},\n"
       << "  \"radius\": {\"components\": 1, \"values\": " << json_list(p0.radius) << "},\n"
       << "  \"velocity\": {\"components\": 3, \"values\": " << json_vec3(p0.vx, p0.vy, p0.vz)
       << "},\n  \"angular_velocity\": {\"components\": 3, \"values\": "
       << json_vec3(p0.wx, p0.wy, p0.wz) << "},\n"
       << "  \"force\": {\"components\": 3, \"values\": " << json_vec3(p0.fx, p0.fy, p0.fz)
       << "},\n  " << json_field(stress) << "}},\n"
       << "\"bonds\": {\"file\": \"bonds_0.vtp\", \"n_points\": " << p0.size()
       << ", \"n\": " << b.size() << ", \"lines\": " << json_list(lines) << ",\n  \"cell_data\": {"
       << "\"id_i\": {\"components\": 1, \"values\": " << json_list(b.id_i) << "},\n"
       << "  \"id_j\": {\"components\": 1, \"values\": " << json_list(b.id_j) << "},\n"
       << "  \"tension\": {\"components\": 1, \"values\": " << json_list(b.col[Bonds::Law::col_tension]) << "},\n"
       << "  \"normal_force_N\": {\"components\": 1, \"values\": " << json_list(normal_force)
       << "},\n  \"shear_force\": {\"components\": 3, \"values\": "
       << json_vec3(b.col[Bonds::Law::col_fsx], b.col[Bonds::Law::col_fsy], b.col[Bonds::Law::col_fsz]) << "},\n"
       << "  \"bond_radius\": {\"components\": 1, \"values\": " << json_list(b.col[Bonds::Law::col_rb]) << "},\n"
       << "  \"intact\": {\"components\": 1, \"values\": " << json_list(b.intact) << "},\n  "
       << json_field(damage) << "}},\n"
       << "\"empty\": [\"empty_particles.vtp\", \"empty_bonds.vtp\"],\n"
       << "\"pvd\": {\"file\": \"particles.pvd\", \"times\": " << json_list(times)
       << ", \"files\": [" << files << "]}\n"
       << "}\n";
  json.close();
  ASSERT_TRUE(json);

  const std::string cmd = fmt::format("/usr/bin/python3 '{}/tests/unit/io/read_vtk.py' '{}'",
                                      FLEXDEM_SOURCE_DIR, dir_.string());
  const int status = std::system(cmd.c_str());
  ASSERT_NE(status, -1) << "could not run: " << cmd;
  ASSERT_TRUE(WIFEXITED(status)) << cmd;
  EXPECT_EQ(WEXITSTATUS(status), 0) << cmd << " (files kept in " << dir_ << ")";
}

TEST_F(VtkTest, files_use_inline_base64_with_uint64_headers) {
  write_particles_vtp(path("p.vtp"), sample_particles(0));
  std::ifstream in(path("p.vtp"));
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string xml = ss.str();
  EXPECT_NE(xml.find("type=\"PolyData\""), std::string::npos);
  EXPECT_NE(xml.find("header_type=\"UInt64\""), std::string::npos);
  EXPECT_NE(xml.find("format=\"binary\""), std::string::npos);
  EXPECT_EQ(xml.find("format=\"ascii\""), std::string::npos);
  EXPECT_NE(xml.find("type=\"Int64\" Name=\"id\""), std::string::npos);
}

// Decodes the base64 text of the <DataArray Name="name"> of a file: its UInt64 byte count, then
// the values (of type T).
template <class T = double>
std::vector<T> read_array(const std::string& xml, const std::string& name) {
  const std::size_t at = xml.find("Name=\"" + name + "\"");
  if (at == std::string::npos) return {};
  const std::size_t begin = xml.find_first_not_of(" \n", xml.find('>', at) + 1);
  const std::size_t end = xml.find('\n', begin);
  static const std::string alphabet =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::vector<unsigned char> bytes;
  unsigned acc = 0;
  int bits = 0;
  for (std::size_t k = begin; k < end && xml[k] != '='; ++k) {
    acc = (acc << 6) | static_cast<unsigned>(alphabet.find(xml[k]));
    bits += 6;
    if (bits >= 8) bits -= 8, bytes.push_back(static_cast<unsigned char>((acc >> bits) & 0xff));
  }
  std::uint64_t count = 0;
  std::memcpy(&count, bytes.data(), sizeof count);
  std::vector<T> v(count / sizeof(T));
  if (bytes.size() < sizeof count + count) return {};
  std::memcpy(v.data(), bytes.data() + sizeof count, count);
  return v;
}

// The writer sends its text out in pieces (a 10^6-sphere bond file is 1.1 GB): arrays several
// pieces long must still be one base64 stream whose values read back exactly.
TEST_F(VtkTest, arrays_longer_than_a_written_piece_read_back_exactly) {
  Particles p;
  const std::size_t n = 200'000;  // a force array of 4.8 MB: two pieces of 3 MiB, two flushes
  for (std::size_t k = 0; k < n; ++k) {
    const double s = static_cast<double>(k);
    const std::size_t i = p.add(static_cast<std::int64_t>(k), {1e-6 * s, 0.5, -s}, 1e-5, 1e-5, 2500);
    p.fx[i] = 1.0 / (s + 3), p.fy[i] = -s, p.fz[i] = 1e-300 * s;
  }
  write_particles_vtp(path("big.vtp"), p);
  std::ifstream in(path("big.vtp"));
  std::stringstream ss;
  ss << in.rdbuf();
  const std::vector<double> force = read_array(ss.str(), "force");
  ASSERT_EQ(force.size(), 3 * n);
  std::size_t wrong = 0;
  for (std::size_t k = 0; k < n; ++k)
    wrong += force[3 * k] != p.fx[k] || force[3 * k + 1] != p.fy[k] || force[3 * k + 2] != p.fz[k];
  EXPECT_EQ(wrong, 0u);
  const std::vector<double> points = read_array(ss.str(), "Points");
  ASSERT_EQ(points.size(), 3 * n);
  EXPECT_EQ(points[3 * (n - 1) + 2], p.z[n - 1]);
}

// The bond file is made piece by piece from the law tables, one after the other: arrays that
// cross both a piece and a table boundary must read back exactly, with NaN where a law lacks
// the array and the law of each bond.
TEST_F(VtkTest, bond_arrays_across_pieces_and_law_tables_read_back_exactly) {
  Particles p;
  for (int k = 0; k < 1000; ++k) p.add(k, {1e-5 * k, 0, 0}, 1e-5, 1e-5, 2500);
  BondSet set;
  // 150,000 bonds per law: a 3-component array is 3.6 MB per table, longer than a piece.
  const std::uint32_t rows = 150'000;
  Bonds& par = set.parallel();
  using S = laws::LinearSpring;
  BondTable<S>& spr = set.of<S>();
  for (std::uint32_t r = 0; r < rows; ++r) {
    const std::uint32_t a = r % 990, b = a + 1 + r % 3, c = b + 1 + r % 5;
    par.add(a, b, a, b, 1e9, 4e8, 4e-4, 1e3, 1, 0, 0);
    par.col[Bonds::Law::col_tension].back() = 1.0 / (r + 3);
    par.col[Bonds::Law::col_fsx].back() = r, par.col[Bonds::Law::col_fsy].back() = -1.0 * r;
    par.col[Bonds::Law::col_fsz].back() = 0.5;
    spr.add_row(b, c, b, c, {1e6, 1e-5, 1.0, -2.0 * r});
  }
  write_bonds_vtp(path("mixed.vtp"), p, set);
  std::ifstream in(path("mixed.vtp"));
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string xml = ss.str();
  const auto tension = read_array(xml, "tension");
  const auto normal = read_array(xml, "normal_force_N");
  const auto shear = read_array(xml, "shear_force");
  const auto law = read_array<std::uint8_t>(xml, "law");
  const auto lines = read_array<std::int64_t>(xml, "connectivity");
  const auto id_j = read_array<std::int64_t>(xml, "id_j");
  ASSERT_EQ(tension.size(), 2u * rows);
  ASSERT_EQ(normal.size(), 2u * rows);
  ASSERT_EQ(shear.size(), 6u * rows);
  ASSERT_EQ(law.size(), 2u * rows);
  ASSERT_EQ(lines.size(), 4u * rows);
  ASSERT_EQ(id_j.size(), 2u * rows);
  std::size_t wrong = 0;
  for (std::size_t r = 0; r < rows; ++r) {
    const std::size_t s = rows + r;  // the spring rows follow the parallel bonds
    wrong += tension[r] != par.col[Bonds::Law::col_tension][r];
    wrong += tension[s] != spr.col[S::col_tension][r] || normal[s] != -tension[s];
    wrong += shear[3 * r] != par.col[Bonds::Law::col_fsx][r] ||
             shear[3 * r + 1] != par.col[Bonds::Law::col_fsy][r] || shear[3 * r + 2] != 0.5;
    wrong += !std::isnan(shear[3 * s]) || !std::isnan(shear[3 * s + 2]);
    wrong += law[r] != 0 || law[s] != 1;
    wrong += lines[2 * r] != par.i[r] || lines[2 * r + 1] != par.j[r];
    wrong += lines[2 * s] != spr.i[r] || lines[2 * s + 1] != spr.j[r];
    wrong += id_j[s] != spr.id_j[r];
  }
  EXPECT_EQ(wrong, 0u);
}

TEST_F(VtkTest, writes_leave_no_temporary_files) {
  const Particles p = sample_particles(0);
  write_particles_vtp(path("p.vtp"), p);
  write_particles_vtp(path("p.vtp"), p);  // overwrite in place
  write_bonds_vtp(path("b.vtp"), p, as_set(sample_bonds(p)));
  write_pvd(path("s.pvd"), {{0.0, "p.vtp"}});
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"b.vtp", "p.vtp", "s.pvd"}));
}

TEST_F(VtkTest, unwritable_path_error_names_path_and_reason) {
  const std::string target = path("missing_dir/p.vtp");
  for (int which = 0; which < 3; ++which) {
    try {
      const Particles p = sample_particles(0);
      if (which == 0) write_particles_vtp(target, p);
      if (which == 1) write_bonds_vtp(target, p, as_set(sample_bonds(p)));
      if (which == 2) write_pvd(target, {});
      ADD_FAILURE() << "expected an exception";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(target), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos)
          << e.what();
    }
  }
}

TEST_F(VtkTest, malformed_extra_fields_are_rejected) {
  const Particles p = sample_particles(0);
  const Bonds b = sample_bonds(p);
  EXPECT_THROW(write_particles_vtp(path("p.vtp"), p, {{"stress", 6, std::vector<double>(29)}}),
               std::invalid_argument);
  EXPECT_THROW(write_particles_vtp(path("p.vtp"), p, {{"radius", 1, std::vector<double>(5)}}),
               std::invalid_argument);
  EXPECT_THROW(write_particles_vtp(path("p.vtp"), p, {{"zero", 0, {}}}), std::invalid_argument);
  EXPECT_THROW(write_bonds_vtp(path("b.vtp"), p, as_set(b), {{"damage", 1, std::vector<double>(5)}}),
               std::invalid_argument);
  EXPECT_FALSE(fs::exists(path("p.vtp")));
  EXPECT_FALSE(fs::exists(path("b.vtp")));
}

}  // namespace
}  // namespace flexdem::io
