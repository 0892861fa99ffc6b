#include "io/state_file.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace flexdem::io {
namespace {

namespace fs = std::filesystem;

// Each test gets its own directory so tests can run in parallel (ctest -j) without clashing.
class StateFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("flexdem_state_") + info->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

// Random finite doubles drawn from all bit patterns (every exponent, every mantissa), mixed with
// the values a decimal round trip most easily gets wrong.
class RandomDoubles {
 public:
  explicit RandomDoubles(std::uint64_t seed) : rng_(seed) {}
  double operator()() {
    static constexpr double kSpecial[] = {0.0,
                                          -0.0,
                                          1e-300,
                                          -1e-300,
                                          std::numeric_limits<double>::denorm_min(),
                                          -std::numeric_limits<double>::denorm_min(),
                                          2.2250738585072009e-308,  // largest subnormal
                                          std::numeric_limits<double>::min(),
                                          std::numeric_limits<double>::max(),
                                          -std::numeric_limits<double>::max(),
                                          0.1,
                                          1.0 / 3.0,
                                          9007199254740993.0,
                                          5e-324};
    if (rng_() % 4 == 0) return kSpecial[rng_() % std::size(kSpecial)];
    for (;;) {
      const double v = std::bit_cast<double>(rng_());
      if (std::isfinite(v)) return v;
    }
  }
  std::uint64_t bits() { return rng_(); }

 private:
  std::mt19937_64 rng_;
};

StateFile random_state(std::size_t n, std::size_t m, std::uint64_t seed) {
  RandomDoubles rnd(seed);
  StateFile s;
  std::set<std::int64_t> used;
  used.insert(std::numeric_limits<std::int64_t>::min());
  used.insert(std::numeric_limits<std::int64_t>::max());
  used.insert(-1);
  while (used.size() < n) used.insert(static_cast<std::int64_t>(rnd.bits()));
  std::vector<std::int64_t> ids(used.begin(), used.end());
  std::shuffle(ids.begin(), ids.end(), std::mt19937_64(seed));  // storage order != id order

  Particles& p = s.particles;
  for (std::size_t k = 0; k < n; ++k) {
    p.add(ids[k], {0, 0, 0}, 1.0, 1.0, 1.0);
    for (auto* a : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.qw, &p.qx, &p.qy,
                    &p.qz, &p.radius, &p.contact_radius, &p.inv_mass, &p.inv_inertia})
      (*a)[k] = rnd();
    p.material[k] = static_cast<std::uint16_t>(rnd.bits());
    p.motion[k] = rnd.bits() % 2 ? Motion::prescribed : Motion::free;
  }

  Bonds& b = s.bonds.parallel();
  std::set<std::pair<std::int64_t, std::int64_t>> pairs;
  while (b.size() < m) {
    const auto si = static_cast<std::uint32_t>(rnd.bits() % n);
    const auto sj = static_cast<std::uint32_t>(rnd.bits() % n);
    if (si == sj || !pairs.insert(std::minmax(ids[si], ids[sj])).second) continue;
    b.add(ids[si], ids[sj], si, sj, rnd(), rnd(), rnd(), rnd(), rnd(), rnd(), rnd());
    const std::size_t k = b.size() - 1;
    b.intact[k] = static_cast<std::uint8_t>(rnd.bits() % 2);
    for (auto* a : {&b.col[Bonds::Law::col_tension], &b.col[Bonds::Law::col_fsx], &b.col[Bonds::Law::col_fsy], &b.col[Bonds::Law::col_fsz], &b.col[Bonds::Law::col_mn], &b.col[Bonds::Law::col_msx], &b.col[Bonds::Law::col_msy], &b.col[Bonds::Law::col_msz]})
      (*a)[k] = rnd();
  }
  b.sort_by_ids();

  s.meta = {{"box_m", "0.1 0.2 0.3"},
            {"seed", std::to_string(seed)},
            {"flexdem_version", "0.1.0"},
            {"empty", ""},
            {"spaces.and-dashes_", "  leading and trailing  "},
            {"utf8", "\xce\xbc\x6d = micrometre, tab\there"}};
  s.time_s = rnd();
  s.step = std::numeric_limits<std::int64_t>::max() - 7;
  s.use_contact_radius = true;
  return s;
}

template <class A, class B>
void expect_bits_equal(const A& a, const B& b, const char* name) {
  ASSERT_EQ(a.size(), b.size()) << name;
  for (std::size_t k = 0; k < a.size(); ++k) {
    using T = typename A::value_type;
    if (std::memcmp(&a[k], &b[k], sizeof(T)) != 0) {
      ADD_FAILURE() << name << "[" << k << "] differs";
      return;
    }
  }
}

void expect_same_state(const StateFile& want, const StateFile& got) {
  const Particles &p = want.particles, &q = got.particles;
#define FLEXDEM_EXPECT_FIELD(obj1, obj2, f) expect_bits_equal(obj1.f, obj2.f, #f)
  FLEXDEM_EXPECT_FIELD(p, q, id);
  FLEXDEM_EXPECT_FIELD(p, q, x);
  FLEXDEM_EXPECT_FIELD(p, q, y);
  FLEXDEM_EXPECT_FIELD(p, q, z);
  FLEXDEM_EXPECT_FIELD(p, q, vx);
  FLEXDEM_EXPECT_FIELD(p, q, vy);
  FLEXDEM_EXPECT_FIELD(p, q, vz);
  FLEXDEM_EXPECT_FIELD(p, q, wx);
  FLEXDEM_EXPECT_FIELD(p, q, wy);
  FLEXDEM_EXPECT_FIELD(p, q, wz);
  FLEXDEM_EXPECT_FIELD(p, q, qw);
  FLEXDEM_EXPECT_FIELD(p, q, qx);
  FLEXDEM_EXPECT_FIELD(p, q, qy);
  FLEXDEM_EXPECT_FIELD(p, q, qz);
  FLEXDEM_EXPECT_FIELD(p, q, radius);
  FLEXDEM_EXPECT_FIELD(p, q, contact_radius);
  FLEXDEM_EXPECT_FIELD(p, q, inv_mass);
  FLEXDEM_EXPECT_FIELD(p, q, inv_inertia);
  FLEXDEM_EXPECT_FIELD(p, q, material);
  FLEXDEM_EXPECT_FIELD(p, q, motion);
  const Bonds &b = want.bonds.parallel(), &c = got.bonds.parallel();
  FLEXDEM_EXPECT_FIELD(b, c, id_i);
  FLEXDEM_EXPECT_FIELD(b, c, id_j);
  FLEXDEM_EXPECT_FIELD(b, c, i);
  FLEXDEM_EXPECT_FIELD(b, c, j);
  // Every column of the law, by its field list.
  for (std::size_t col = 0; col < Bonds::fields.size(); ++col)
    expect_bits_equal(b.col[col], c.col[col], std::string(Bonds::fields[col].name).c_str());
  FLEXDEM_EXPECT_FIELD(b, c, intact);
#undef FLEXDEM_EXPECT_FIELD
  EXPECT_EQ(want.meta, got.meta);
  EXPECT_EQ(std::bit_cast<std::uint64_t>(want.time_s), std::bit_cast<std::uint64_t>(got.time_s));
  EXPECT_EQ(want.step, got.step);
  EXPECT_EQ(want.use_contact_radius, got.use_contact_radius);
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void spit(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

TEST_F(StateFileTest, round_trip_is_bit_identical_for_every_field) {
  const StateFile s = random_state(400, 1200, 12345);
  write_state(path("s.state"), s);
  const StateFile r = read_state(path("s.state"));
  expect_same_state(s, r);
  // Forces are not stored: they come back as zero for the first step to recompute.
  for (auto* a : {&r.particles.fx, &r.particles.fy, &r.particles.fz, &r.particles.tx,
                  &r.particles.ty, &r.particles.tz}) {
    ASSERT_EQ(a->size(), r.particles.size());
    EXPECT_TRUE(std::all_of(a->begin(), a->end(), [](double v) { return v == 0.0; }));
  }
  // Writing what was read reproduces the file byte for byte.
  write_state(path("again.state"), r);
  EXPECT_EQ(slurp(path("s.state")), slurp(path("again.state")));
}

TEST_F(StateFileTest, negative_zero_subnormals_and_extreme_ids_survive) {
  StateFile s;
  const double values[] = {-0.0, std::numeric_limits<double>::denorm_min(), 1e-300,
                           std::numeric_limits<double>::max(), -4.9406564584124654e-324};
  const std::int64_t ids[] = {std::numeric_limits<std::int64_t>::min(), -1, 0,
                              (std::int64_t{1} << 53) + 1,
                              std::numeric_limits<std::int64_t>::max()};
  for (std::size_t k = 0; k < 5; ++k) {
    s.particles.add(ids[k], {values[k], -values[k], 0.0}, 1e-3, 1e-3, 2500);
    s.particles.vx[k] = values[(k + 1) % 5];
  }
  s.bonds.parallel().add(ids[0], ids[4], 0, 4, -0.0, 1e-300, 5e-324, 1.0, -0.0, 0.0, 1.0);
  s.bonds.parallel().sort_by_ids();
  write_state(path("s.state"), s);
  const StateFile r = read_state(path("s.state"));
  expect_same_state(s, r);
  EXPECT_TRUE(std::signbit(r.particles.x[0]));
  EXPECT_EQ(r.particles.id[0], std::numeric_limits<std::int64_t>::min());
  EXPECT_EQ(r.particles.id[4], std::numeric_limits<std::int64_t>::max());
}

TEST_F(StateFileTest, bonds_are_sorted_by_ids_and_storage_indices_resolved_on_read) {
  StateFile s;
  // Storage order deliberately differs from id order.
  for (std::int64_t id : {30, 10, 20, 40}) s.particles.add(id, {double(id), 0, 0}, 1, 1, 1);
  s.bonds.parallel().add(30, 40, 0, 3, 1, 1, 1, 1, 1, 0, 0);
  s.bonds.parallel().add(20, 10, 2, 1, 2, 2, 2, 2, 1, 0, 0);  // add() swaps to id_i < id_j
  s.bonds.parallel().add(10, 30, 1, 0, 3, 3, 3, 3, 1, 0, 0);
  // Clobber the storage indices: the reader must derive them from the ids alone.
  std::fill(s.bonds.parallel().i.begin(), s.bonds.parallel().i.end(), 0u);
  std::fill(s.bonds.parallel().j.begin(), s.bonds.parallel().j.end(), 0u);
  write_state(path("s.state"), s);
  const StateFile r = read_state(path("s.state"));
  const Bonds& b = r.bonds.parallel();
  ASSERT_EQ(b.size(), 3u);
  EXPECT_EQ(b.id_i, (std::vector<std::int64_t>{10, 10, 30}));
  EXPECT_EQ(b.id_j, (std::vector<std::int64_t>{20, 30, 40}));
  EXPECT_EQ(b.col[Bonds::Law::col_kn][0], 2.0);
  for (std::size_t k = 0; k < b.size(); ++k) {
    EXPECT_EQ(r.particles.id[b.i[k]], b.id_i[k]);
    EXPECT_EQ(r.particles.id[b.j[k]], b.id_j[k]);
  }
}

TEST_F(StateFileTest, empty_state_round_trips) {
  StateFile s;
  write_state(path("s.state"), s);
  const StateFile r = read_state(path("s.state"));
  EXPECT_EQ(r.particles.size(), 0u);
  EXPECT_EQ(r.bonds.size(), 0u);
  EXPECT_TRUE(r.meta.empty());
}

TEST_F(StateFileTest, write_replaces_file_atomically_and_leaves_no_temporary_file) {
  StateFile s = random_state(10, 5, 1);
  write_state(path("s.state"), s);
  s.step = 99;
  write_state(path("s.state"), s);
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename());
  EXPECT_EQ(names, std::vector<std::string>{"s.state"});
  EXPECT_EQ(read_state(path("s.state")).step, 99);
}

TEST_F(StateFileTest, write_to_missing_directory_names_path_and_reason) {
  const std::string target = path("no/such/dir/s.state");
  try {
    write_state(target, StateFile{});
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(target), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos)
        << e.what();
  }
}

TEST_F(StateFileTest, write_rejects_content_the_reader_would_reject) {
  auto expect_rejected = [&](const StateFile& s, const std::string& what) {
    try {
      write_state(path("bad.state"), s);
      ADD_FAILURE() << "expected rejection: " << what;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(path("bad.state")));
  };
  const StateFile good = random_state(4, 2, 7);
  StateFile s = good;
  s.meta["bad key"] = "x";
  expect_rejected(s, "invalid metadata key 'bad key'");
  s = good;
  s.meta["k"] = "two\nlines";
  expect_rejected(s, "metadata value of 'k' spans lines");
  s = good;
  s.particles.vy[2] = std::nan("");
  expect_rejected(s, "non-finite vy");
  s = good;
  s.bonds.parallel().col[Bonds::Law::col_kn][1] = -INFINITY;
  expect_rejected(s, "non-finite kn");
  s = good;
  s.particles.id[1] = s.particles.id[0];
  expect_rejected(s, "appears twice");
  s = good;
  s.bonds.parallel().id_j[0] = std::numeric_limits<std::int64_t>::max() - 1;
  expect_rejected(s, "unknown particle id");
  s = good;
  s.bonds.parallel().id_i[1] = s.bonds.parallel().id_i[0], s.bonds.parallel().id_j[1] = s.bonds.parallel().id_j[0];
  expect_rejected(s, "appears twice");
  s = good;
  s.time_s = INFINITY;
  expect_rejected(s, "time_s is not finite");
}

// A small file written by hand in the documented format. Line numbers matter to the error tests.
std::vector<std::string> example_lines() {
  return {
      "flexdem-state 1",       // 1
      "# written by hand",     // 2
      "time_s 0.5",            // 3
      "step 10",               // 4
      "use_contact_radius 0",  // 5
      "meta box_m 1 1 1",      // 6
      "particles 2",           // 7
      "id x y z vx vy vz wx wy wz qw qx qy qz radius contact_radius inv_mass inv_inertia "
      "material motion",                                                                    // 8
      "1 0 0 0 0 0 0 0 0 0 1 0 0 0 0.5 0.5 1 1 0 0",                                        // 9
      "2 1 0 0 -1.5 0 0 0 0 0 1 0 0 0 0.5 0.6 1 1 3 1",                                     // 10
      "bonds 1",                                                                            // 11
      "id_i id_j law kn kt rb hertz_k intact tension fsx fsy fsz mn msx msy msz nx ny nz",  // 12
      "1 2 0 1e9 4e8 0.4 1e3 1 -2.5 0 0 0 0 0 0 0 1 0 0",                                   // 13
      "end",                                                                                // 14
  };
}

std::string join(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

TEST_F(StateFileTest, hand_written_file_in_documented_format_is_read) {
  spit(path("hand.state"), join(example_lines()));
  const StateFile s = read_state(path("hand.state"));
  EXPECT_EQ(s.time_s, 0.5);
  EXPECT_EQ(s.step, 10);
  EXPECT_FALSE(s.use_contact_radius);
  EXPECT_EQ(s.meta.at("box_m"), "1 1 1");
  ASSERT_EQ(s.particles.size(), 2u);
  EXPECT_EQ(s.particles.vx[1], -1.5);
  EXPECT_EQ(s.particles.contact_radius[1], 0.6);
  EXPECT_EQ(s.particles.material[1], 3);
  EXPECT_EQ(s.particles.motion[1], Motion::prescribed);
  ASSERT_EQ(s.bonds.size(), 1u);
  EXPECT_EQ(s.bonds.parallel().col[Bonds::Law::col_tension][0], -2.5);
  EXPECT_EQ(s.bonds.parallel().col[Bonds::Law::col_kt][0], 4e8);
  EXPECT_EQ(s.bonds.parallel().j[0], 1u);
  // A version-1 file has no strengths: its bonds never break.
  EXPECT_EQ(s.bonds.parallel().col[Bonds::Law::col_sigma_c][0], INFINITY);
  EXPECT_EQ(s.bonds.parallel().col[Bonds::Law::col_tau_c][0], INFINITY);
}

// Version 2 adds the strengths sigma_c and tau_c after hertz_k; +inf (never breaks) is legal there.
std::vector<std::string> example_lines_v2() {
  auto lines = example_lines();
  lines[0] = "flexdem-state 2";
  lines[11] = "id_i id_j law kn kt rb hertz_k sigma_c tau_c intact tension fsx fsy fsz mn msx msy "
              "msz nx ny nz";
  lines[12] = "1 2 0 1e9 4e8 0.4 1e3 3e7 inf 0 -2.5 0 0 0 0 0 0 0 1 0 0";
  return lines;
}

TEST_F(StateFileTest, version_2_file_carries_bond_strengths_and_broken_state) {
  spit(path("v2.state"), join(example_lines_v2()));
  const StateFile s = read_state(path("v2.state"));
  ASSERT_EQ(s.bonds.size(), 1u);
  EXPECT_EQ(s.bonds.parallel().col[Bonds::Law::col_sigma_c][0], 3e7);
  EXPECT_EQ(s.bonds.parallel().col[Bonds::Law::col_tau_c][0], INFINITY);
  EXPECT_EQ(s.bonds.parallel().intact[0], 0);
  EXPECT_EQ(s.bonds.parallel().col[Bonds::Law::col_tension][0], -2.5);
  // Written back, it reads the same (a finite and an infinite strength survive the round trip).
  write_state(path("v2b.state"), s);
  const StateFile t = read_state(path("v2b.state"));
  EXPECT_EQ(t.bonds.parallel().col[Bonds::Law::col_sigma_c][0], 3e7);
  EXPECT_EQ(t.bonds.parallel().col[Bonds::Law::col_tau_c][0], INFINITY);
  EXPECT_EQ(t.bonds.parallel().intact[0], 0);
}


// Expects read_state to fail with "<file>:<line>: ..." containing `problem`.
void expect_read_error(const std::string& file, const std::string& text, int line,
                       const std::string& problem) {
  spit(file, text);
  try {
    read_state(file);
    ADD_FAILURE() << "expected a StateFileError for: " << problem;
  } catch (const StateFileError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(file + ":" + std::to_string(line) + ": ", 0), 0u) << msg;
    EXPECT_NE(msg.find(problem), std::string::npos) << msg;
    EXPECT_EQ(e.file(), file);
    EXPECT_EQ(e.line(), line);
  }
}

std::string with_line(int line, const std::string& replacement) {
  auto lines = example_lines();
  lines.at(static_cast<std::size_t>(line - 1)) = replacement;
  return join(lines);
}

TEST_F(StateFileTest, only_strengths_may_be_infinite_and_only_positive) {
  auto lines = example_lines_v2();
  lines[12] = "1 2 0 1e9 4e8 0.4 1e3 -inf 1e7 1 -2.5 0 0 0 0 0 0 0 1 0 0";
  expect_read_error(path("a"), join(lines), 13,
                    "non-finite value '-inf' in column 'sigma_c' (only +inf is allowed here)");
  lines[12] = "1 2 0 inf 4e8 0.4 1e3 1e7 1e7 1 -2.5 0 0 0 0 0 0 0 1 0 0";
  expect_read_error(path("b"), join(lines), 13, "non-finite value 'inf' in column 'kn'");
  // A version-2 header row in a version-1 file is named as wrong.
  lines = example_lines_v2();
  lines[0] = "flexdem-state 1";
  expect_read_error(path("c"), join(lines), 12,
                    "bond header row must be 'id_i id_j law kn kt rb hertz_k intact tension");
}

TEST_F(StateFileTest, wrong_magic_is_reported_with_file_and_line) {
  expect_read_error(path("a"), with_line(1, "flexdem-stat 1"), 1, "not a flexdem state file");
  expect_read_error(path("b"), "", 1, "empty file");
}

std::vector<std::string> example_lines_v3() {
  auto lines = example_lines();
  lines[0] = "flexdem-state 3";
  lines[10] = "bonds parallel 1";
  lines[11] = "id_i id_j kn kt rb hertz_k sigma_c tau_c intact tension fsx fsy fsz mn msx msy msz "
              "nx ny nz";
  lines[12] = "1 2 1e9 4e8 0.4 1e3 3e7 inf 1 -2.5 0 0 0 0 0 0 0 1 0 0";
  return lines;
}

TEST_F(StateFileTest, version_3_has_a_bond_section_per_law_and_reads_each_into_its_table) {
  auto lines = example_lines_v3();
  // A spring between the same two particles would bond the pair twice; give it a third particle.
  lines[6] = "particles 3";
  lines.insert(lines.begin() + 10, "3 2 0 0 0 0 0 0 0 0 1 0 0 0 0.5 0.5 1 1 0 0");
  lines.insert(lines.end() - 1, "bonds linear_spring 1");
  lines.insert(lines.end() - 1, "id_i id_j k rest_length f_c intact tension");
  lines.insert(lines.end() - 1, "2 3 2e4 1 inf 1 0.25");
  spit(path("v3.state"), join(lines));
  const StateFile r = read_state(path("v3.state"));
  ASSERT_EQ(r.bonds.parallel().size(), 1u);
  const auto& springs = r.bonds.of<laws::LinearSpring>();
  ASSERT_EQ(springs.size(), 1u);
  EXPECT_EQ(springs.id_i[0], 2);
  EXPECT_EQ(springs.i[0], 1u);
  EXPECT_EQ(springs.j[0], 2u);
  EXPECT_EQ(springs.col[laws::LinearSpring::col_k][0], 2e4);
  EXPECT_EQ(springs.col[laws::LinearSpring::col_f_c][0], INFINITY);
  EXPECT_EQ(springs.col[laws::LinearSpring::col_tension][0], 0.25);
  // Written back: the same sections, and the same numbers.
  write_state(path("v3b.state"), r);
  EXPECT_EQ(read_state(path("v3b.state")).bonds.of<laws::LinearSpring>().col, springs.col);
}

TEST_F(StateFileTest, version_3_bond_sections_with_an_unknown_law_or_twice_are_reported) {
  auto unknown = example_lines_v3();
  unknown[10] = "bonds glue 1";
  expect_read_error(path("a"), join(unknown), 11,
                    "unknown bond law 'glue' (this build knows parallel, linear_spring)");
  auto twice = example_lines_v3();
  twice.insert(twice.end() - 1, "bonds parallel 0");
  twice.insert(twice.end() - 1, twice[11]);
  expect_read_error(path("b"), join(twice), 14, "a second section of parallel bonds");
  auto old_header = example_lines_v3();
  old_header[10] = "bonds 1";
  expect_read_error(path("c"), join(old_header), 11,
                    "expected 'bonds <law> <count>' or 'end', found 'bonds 1'");
  // The v2 header (with its law column) is not the v3 one.
  auto law_column = example_lines_v2();
  law_column[0] = "flexdem-state 3";
  law_column[10] = "bonds parallel 1";
  expect_read_error(path("d"), join(law_column), 12, "parallel bond header row must be 'id_i id_j kn");
}

TEST_F(StateFileTest, unsupported_version_is_reported_with_file_and_line) {
  expect_read_error(path("a"), with_line(1, "flexdem-state 4"), 1,
                    "unsupported state file version 4 (this build reads versions 1 to 3)");
  expect_read_error(path("b"), with_line(1, "flexdem-state 0"), 1,
                    "unsupported state file version 0");
}

TEST_F(StateFileTest, truncated_file_is_reported_with_file_and_line) {
  const std::string full = join(example_lines());
  // Cut inside the second particle row: the partial row has too few columns.
  const std::size_t cut = full.find("2 1 0 0 -1.5") + 8;
  expect_read_error(path("a"), full.substr(0, cut), 10, "particle row has 4 columns, expected 20");
  // Cut at a row boundary: the missing rows are named.
  auto lines = example_lines();
  lines.resize(9);
  expect_read_error(path("b"), join(lines), 10,
                    "unexpected end of file (truncated?): expected 2 particle rows, found 1");
  // Only the end marker is missing.
  lines = example_lines();
  lines.pop_back();
  expect_read_error(path("c"), join(lines), 14, "expected 'end'");
}

TEST_F(StateFileTest, counts_that_do_not_match_the_rows_are_reported) {
  expect_read_error(path("a"), with_line(7, "particles 1"), 10, "expected 'bonds <count>'");
  expect_read_error(path("b"), with_line(11, "bonds 0"), 13, "expected 'end' after the bond rows");
  expect_read_error(path("c"), with_line(11, "bonds 2"), 14, "bond row has 1 columns, expected 19");
}

TEST_F(StateFileTest, unknown_particle_id_in_bond_is_reported) {
  expect_read_error(path("a"), with_line(13, "1 7 0 1e9 4e8 0.4 1e3 1 -2.5 0 0 0 0 0 0 0 1 0 0"),
                    13, "bond refers to unknown particle id 7");
}

TEST_F(StateFileTest, bond_with_id_i_not_below_id_j_is_reported) {
  expect_read_error(path("a"), with_line(13, "2 1 0 1e9 4e8 0.4 1e3 1 -2.5 0 0 0 0 0 0 0 1 0 0"),
                    13, "bond needs id_i < id_j, found 2 >= 1");
}

TEST_F(StateFileTest, duplicate_particle_id_is_reported) {
  expect_read_error(path("a"), with_line(10, "1 1 0 0 -1.5 0 0 0 0 0 1 0 0 0 0.5 0.6 1 1 3 1"), 10,
                    "duplicate particle id 1 (first on line 9)");
}

TEST_F(StateFileTest, duplicate_bond_is_reported) {
  auto lines = example_lines();
  lines[10] = "bonds 2";
  lines.insert(lines.begin() + 13, lines[12]);
  expect_read_error(path("a"), join(lines), 14, "duplicate bond (1, 2) (first on line 13)");
}

TEST_F(StateFileTest, non_finite_value_is_reported) {
  expect_read_error(path("a"), with_line(9, "1 0 0 nan 0 0 0 0 0 0 1 0 0 0 0.5 0.5 1 1 0 0"), 9,
                    "non-finite value 'nan' in column 'z'");
  expect_read_error(path("b"), with_line(13, "1 2 0 1e9 4e8 0.4 inf 1 -2.5 0 0 0 0 0 0 0 1 0 0"),
                    13, "non-finite value 'inf' in column 'hertz_k'");
  expect_read_error(path("c"), with_line(3, "time_s 1e999"), 3,
                    "number '1e999' in column 'time_s' is outside the range of a double");
}

TEST_F(StateFileTest, malformed_number_is_reported) {
  expect_read_error(path("a"), with_line(9, "1 0 0 0 0 0 0 0 0 0 1 0 0 0 0.5x 0.5 1 1 0 0"), 9,
                    "malformed number '0.5x' in column 'radius'");
  expect_read_error(path("b"), with_line(10, "2.0 1 0 0 -1.5 0 0 0 0 0 1 0 0 0 0.5 0.6 1 1 3 1"),
                    10, "malformed integer '2.0' in column 'id'");
  expect_read_error(path("c"), with_line(10, "2 1 0 0 -1.5 0 0 0 0 0 1 0 0 0 0.5 0.6 1 1 70000 1"),
                    10, "integer '70000' in column 'material' is out of range");
  expect_read_error(path("d"), with_line(13, "1 2 0 1e9 4e8 0.4 1e3 2 -2.5 0 0 0 0 0 0 0 1 0 0"),
                    13, "intact must be 0 or 1");
}

TEST_F(StateFileTest, malformed_header_lines_are_reported) {
  expect_read_error(path("a"), with_line(8, "id x y z"), 8, "particle header row must be 'id x y");
  expect_read_error(path("b"), with_line(4, "# step removed"), 7,
                    "missing 'step' line before 'particles'");
  expect_read_error(path("c"), with_line(6, "meta bad/key 1"), 6, "invalid metadata key 'bad/key'");
  expect_read_error(path("d"), with_line(6, "gravity 0 0 -9.81"), 6, "unknown line 'gravity");
}

TEST_F(StateFileTest, missing_file_is_reported_with_reason) {
  const std::string file = path("absent.state");
  try {
    read_state(file);
    FAIL() << "expected a StateFileError";
  } catch (const StateFileError& e) {
    EXPECT_EQ(std::string(e.what()), file + ": cannot open: No such file or directory");
    EXPECT_EQ(e.line(), 0);
  }
}

}  // namespace
}  // namespace flexdem::io
