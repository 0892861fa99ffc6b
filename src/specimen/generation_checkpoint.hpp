#pragma once
// What a generation (specimen/generation.hpp) keeps in its checkpoint besides the engine State:
// the "gen.*" sections (docs/checkpoints.md): where the run stands (the compaction with its
// minimiser, or the relaxation after bonding), what the start drew (the diameters and the random
// generator's state), and what was measured before the bonds (the packing density, the bonding
// gap). With them and the State a resumed generation continues bit for bit.
#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include "io/checkpoint.hpp"
#include "specimen/compaction.hpp"

namespace flexdem::specimen {

struct GenerationCheckpoint {
  // Top-level stage of the run: the compaction (placement included) or the relaxation after
  // bonding.
  enum Stage : std::int64_t { compaction = 0, relax = 1 };
  Stage stage = compaction;
  std::vector<double> diameters;      // [n] as drawn (or read), in particle order
  std::mt19937_64 rng;                // the generator after the draws
  std::array<double, 3> box_m{0, 0, 0};  // the target box
  CompactionProgress progress;
  std::int64_t relax_done = 0;        // relaxation steps taken
  double dt_s = 0;                    // the relaxation's time step
  std::vector<double> pd_f64;         // packing density measured before bonding: mean, per cuboid
  std::vector<double> pd_cuboids;     // its cuboids, flattened
  double bond_gap_m = 0;              // surface gap up to which pairs were bonded
  double wall_s = 0;                  // wall time of the run up to the checkpoint

  /// Writes the sections after the State's.
  void save(io::CheckpointWriter& w) const;
  /// Reads the sections; a checkpoint without gen.bond_gap keeps bond_gap_m as it is. Throws
  /// io::CheckpointError naming the file and section for what is malformed.
  void load(const io::CheckpointReader& r);
};

}  // namespace flexdem::specimen
