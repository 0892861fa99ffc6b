// Checkpoint archive (io/checkpoint.hpp): bit-exact round trip, and a clear error for every way a
// file can be damaged: cut anywhere, a flipped byte, another version, a missing section.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "io/checkpoint.hpp"
#include "io/checkpoint_state.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"

namespace {

using flexdem::io::CheckpointError;
using flexdem::io::CheckpointReader;
using flexdem::io::CheckpointWriter;

std::string sample() {
  CheckpointWriter w;
  flexdem::avec<double> x;
  for (double v : {1.0, -0.0, 1e-310, std::numeric_limits<double>::infinity(), 0.1}) x.push_back(v);
  w.put("x", x);
  w.put("ids", std::vector<std::int64_t>{7, -3, 1LL << 60});
  w.put_scalar("dt", 3e-10);
  w.put_text("kind", "bend");
  return w.bytes();
}

TEST(Checkpoint, round_trip_keeps_every_bit) {
  const CheckpointReader r = CheckpointReader::parse(sample(), "mem");
  flexdem::avec<double> x;
  r.get("x", x);
  ASSERT_EQ(x.size(), 5u);
  EXPECT_TRUE(std::signbit(x[1]));          // -0.0 stays negative zero
  EXPECT_EQ(x[2], 1e-310);                  // subnormal kept
  EXPECT_TRUE(std::isinf(x[3]));
  EXPECT_EQ(x[4], 0.1);
  std::vector<std::int64_t> ids;
  r.get("ids", ids);
  EXPECT_EQ(ids, (std::vector<std::int64_t>{7, -3, 1LL << 60}));
  EXPECT_EQ(r.scalar_f64("dt"), 3e-10);
  EXPECT_EQ(r.text("kind"), "bend");
}

TEST(Checkpoint, a_file_cut_at_any_byte_is_reported_not_read) {
  const std::string b = sample();
  for (std::size_t n = 0; n < b.size(); ++n) {
    try {
      CheckpointReader::parse(std::string_view(b).substr(0, n), "cut");
      ADD_FAILURE() << "a file cut to " << n << " of " << b.size() << " bytes was accepted";
    } catch (const CheckpointError& e) {
      const std::string m = e.what();
      EXPECT_TRUE(m.find("truncated") != std::string::npos ||
                  m.find("not a flexdem checkpoint") != std::string::npos ||
                  m.find("corrupted") != std::string::npos)
          << n << ": " << m;
    }
  }
}

TEST(Checkpoint, a_flipped_byte_fails_the_checksum_or_the_structure) {
  const std::string b = sample();
  for (std::size_t k = 0; k < b.size(); ++k) {
    std::string c = b;
    c[k] = static_cast<char>(c[k] ^ 0x10);
    EXPECT_THROW(CheckpointReader::parse(c, "flipped"), CheckpointError) << "byte " << k;
  }
}

TEST(Checkpoint, another_version_and_missing_sections_get_clear_messages) {
  std::string b = sample();
  b[16] = 9;  // the version field follows the 16-byte magic
  try {
    CheckpointReader::parse(b, "v9");
    ADD_FAILURE();
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("version 9"), std::string::npos) << e.what();
  }
  const CheckpointReader r = CheckpointReader::parse(sample(), "mem");
  try {
    (void)r.scalar_f64("nope");
    ADD_FAILURE();
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("no section 'nope'"), std::string::npos);
  }
  try {
    (void)r.text("x");
    ADD_FAILURE();
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("holds f64, expected text"), std::string::npos);
  }
}

TEST(Checkpoint, engine_state_round_trips_and_the_resumed_engine_steps_identically) {
  flexdem::Model m = flexdem::testing::alumina_model(1e-9, 0.9, 0.5, 2e-6);
  flexdem::State s;
  for (int k = 0; k < 5; ++k)
    s.particles.add(k, {32e-6 * k, 0.3e-6 * k, 0}, 15e-6, 15e-6, 3980.0);
  s.particles.add(5, {64e-6, 30.599e-6, 0}, 15e-6, 15e-6, 3980.0);  // 1 nm into particle 2
  for (std::uint32_t k = 0; k + 1 < 5; ++k)
    flexdem::testing::bond(m, s, k, k + 1, 1e15, 1e15 / 1.16, 11e-6);
  s.particles.vx[0] = -0.01, s.particles.vz[4] = 0.02, s.particles.vy[5] = -0.05;
  flexdem::Engine e(m, s);
  e.run(50);
  CheckpointWriter w;
  flexdem::io::save_state(w, s);
  flexdem::State t;
  flexdem::io::load_state(CheckpointReader::parse(w.bytes(), "mem"), t);
  EXPECT_EQ(flexdem::io::state_bits_hash(s), flexdem::io::state_bits_hash(t));
  EXPECT_EQ(t.step, 50);
  EXPECT_EQ(t.bonds.size(), 4u);
  EXPECT_GT(t.contacts.size(), 0u);  // the Verlet list and its history came along
  // The original and the restored state take the same next 50 steps, bit for bit.
  flexdem::Engine resumed(m, t, flexdem::Engine::Resume{});
  e.run(50);
  resumed.run(50);
  EXPECT_EQ(flexdem::io::state_bits_hash(s), flexdem::io::state_bits_hash(t));
}

TEST(Checkpoint, strengths_broken_flags_and_fracture_energy_round_trip_and_are_absent_without_failure) {
  using L = flexdem::Bonds::Law;
  flexdem::Model m = flexdem::testing::alumina_model(1e-9, 0.9, 0.5, 2e-6);
  flexdem::State s;
  for (int k = 0; k < 4; ++k) s.particles.add(k, {32e-6 * k, 0, 0}, 15e-6, 15e-6, 3980.0);
  for (std::uint32_t k = 0; k + 1 < 4; ++k)
    flexdem::testing::bond(m, s, k, k + 1, 1e15, 1e15 / 1.16, 11e-6);
  // Without finite strengths the checkpoint has no strength or fracture sections (its bytes are
  // those of a build before failure existed), and they read back as +inf and 0.
  {
    CheckpointWriter w;
    flexdem::io::save_state(w, s);
    const CheckpointReader r = CheckpointReader::parse(w.bytes(), "mem");
    EXPECT_FALSE(r.has("bonds.sigma_c"));
    EXPECT_FALSE(r.has("energy.fracture"));
    flexdem::State t;
    flexdem::io::load_state(r, t);
    EXPECT_EQ(t.bonds.parallel().col[L::col_sigma_c][2], INFINITY);
    EXPECT_EQ(t.bonds.parallel().col[L::col_tau_c][0], INFINITY);
    EXPECT_EQ(t.energy.fracture, 0.0);
  }
  s.bonds.parallel().col[L::col_sigma_c][1] = 3e7;
  s.bonds.parallel().col[L::col_tau_c][2] = 2e7;
  s.bonds.parallel().intact[1] = 0;
  s.energy.fracture = 1.5e-12;
  CheckpointWriter w;
  flexdem::io::save_state(w, s);
  flexdem::State t;
  flexdem::io::load_state(CheckpointReader::parse(w.bytes(), "mem"), t);
  EXPECT_EQ(t.bonds.parallel().col[L::col_sigma_c][1], 3e7);
  EXPECT_EQ(t.bonds.parallel().col[L::col_sigma_c][0], INFINITY);
  EXPECT_EQ(t.bonds.parallel().col[L::col_tau_c][2], 2e7);
  EXPECT_EQ(t.bonds.parallel().intact[1], 0);
  EXPECT_EQ(t.energy.fracture, 1.5e-12);
  EXPECT_EQ(flexdem::io::state_bits_hash(s), flexdem::io::state_bits_hash(t));
}

}  // namespace
