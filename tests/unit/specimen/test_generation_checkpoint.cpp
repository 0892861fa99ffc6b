// The gen.* checkpoint sections of a generation (specimen/generation_checkpoint.hpp): they round
// trip, the random generator included, and a malformed section is a CheckpointError naming it.
#include <gtest/gtest.h>

#include <string>

#include "io/checkpoint.hpp"
#include "specimen/generation_checkpoint.hpp"

namespace flexdem::specimen {
namespace {

GenerationCheckpoint sample() {
  GenerationCheckpoint c;
  c.stage = GenerationCheckpoint::relax;
  c.diameters = {30e-6, 31e-6};
  c.rng.seed(7);
  c.rng.discard(5);
  c.box_m = {1e-3, 2e-4, 2e-4};
  c.progress.phase = CompactionProgress::cores;
  c.progress.stages_done = 12;
  c.progress.fire.iterations = 345;
  c.progress.rep.touching_pairs = 9, c.progress.rep.reached = true;
  c.progress.rep.stage_a_contact_pairs = 4;
  c.relax_done = 17, c.dt_s = 3e-10;
  c.pd_f64 = {0.58, 0.59}, c.pd_cuboids = {1e-4, 2e-4, 3e-4};
  c.bond_gap_m = 12e-6, c.wall_s = 1.5;
  return c;
}

TEST(GenerationCheckpoint, the_sections_round_trip_with_the_random_generator) {
  const GenerationCheckpoint a = sample();
  io::CheckpointWriter w;
  a.save(w);
  GenerationCheckpoint b;
  b.load(io::CheckpointReader::parse(w.bytes(), "mem"));
  EXPECT_EQ(b.stage, a.stage);
  EXPECT_EQ(b.diameters, a.diameters);
  EXPECT_EQ(b.rng, a.rng);
  EXPECT_EQ(b.box_m, a.box_m);
  EXPECT_EQ(b.progress.phase, a.progress.phase);
  EXPECT_EQ(b.progress.stages_done, 12);
  EXPECT_EQ(b.progress.fire.iterations, 345);
  EXPECT_TRUE(b.progress.rep.reached);
  EXPECT_EQ(b.progress.rep.stage_a_contact_pairs, 4);
  EXPECT_EQ(b.relax_done, 17);
  EXPECT_EQ(b.pd_f64, a.pd_f64);
  EXPECT_EQ(b.pd_cuboids, a.pd_cuboids);
  EXPECT_EQ(b.bond_gap_m, 12e-6);
  EXPECT_EQ(b.wall_s, 1.5);
}

TEST(GenerationCheckpoint, a_malformed_section_names_it) {
  GenerationCheckpoint a = sample();
  a.pd_cuboids = {1e-4};  // not 3 per cuboid
  io::CheckpointWriter w;
  a.save(w);
  GenerationCheckpoint b;
  try {
    b.load(io::CheckpointReader::parse(w.bytes(), "mem"));
    FAIL() << "no error";
  } catch (const io::CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("packing-density sections are malformed"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace flexdem::specimen
