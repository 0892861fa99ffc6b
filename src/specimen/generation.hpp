#pragma once
// A specimen generation (spec §4): the sizes drawn from the PSD (or a packing read from a file),
// placed at random, compressed into the target box (specimen/compaction.hpp), measured by nested
// cuboids, bonded (scene/bonding.hpp) and released with a short damped relaxation. The spec is
// what a generator config describes (app/generate_config.hpp reads it); the checkpoint holds the
// State and the "gen.*" sections (specimen/generation_checkpoint.hpp). `flexdem generate`
// (app/generate_command.cpp) is a thin command over it: it prepares the output directory,
// decides at each safe point whether to write a checkpoint or stop, writes the specimen's files
// and prints.
#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/material.hpp"
#include "core/model.hpp"
#include "core/state.hpp"
#include "io/checkpoint.hpp"
#include "scene/bonding.hpp"
#include "specimen/compaction.hpp"
#include "specimen/generation_checkpoint.hpp"
#include "specimen/packing_density.hpp"
#include "specimen/psd.hpp"

namespace flexdem::specimen {

/// Everything a generation is told; `source_name` (the config's file) names it in messages.
struct GenerationSpec {
  std::string source_name;
  std::uint64_t seed = 1;
  Material material;
  PsdSpec psd;                       // validated
  bool import_csv = false;           // specimen.source = "csv": a packing from import_file
  std::string import_file;
  double import_unit_m = 1;          // the length unit of its numbers
  bool box_from_particles = true;    // the nominal box is the packing's bounding box
  std::size_t n = 9500;              // particles to draw
  std::array<double, 3> box_m{4.27e-3, 235e-6, 256e-6};
  double solid_volume_m3 = 0;        // > 0: the drawn sizes are rescaled to it
  double shell_m = 6e-6;
  double initial_box_ratio = 132;    // V_box / V_particles of the random placement
  CompactionParams compaction;       // its target box is the box
  std::string procedure = "soft_shells", walls = "physical";  // as the config spells them
  BondSpec bond;                     // kn, kt, radius; the rule is the generator's
  std::int64_t target_bonds = 0;     // > 0: bond the N pairs of smallest gap
  std::vector<double> packing_fractions;  // empty: the default cuboids
  double force_bound_N = 5e-5;       // largest residual contact force of a good specimen
  std::int64_t relax_steps = 1000;
  double relax_damping_per_s = 1e6;
};

class Generation {
 public:
  /// `started`: when this process began the run (a checkpoint's wall time counts from it).
  Generation(const GenerationSpec& spec, std::string dir,
             std::chrono::steady_clock::time_point started);
  Generation(const Generation&) = delete;
  Generation& operator=(const Generation&) = delete;

  /// A fresh run: the diameters drawn (and rescaled to the solid volume), or the packing file
  /// read and centred at the origin (the frame of the bending test, spec §5). Then the checks of
  /// prepare(). Throws InputError naming the config's file.
  void draw();
  /// A resumed run: the State and the gen.* sections of its checkpoint; then the checks.
  void resume(const io::CheckpointReader& r);

  /// Places, compacts (an imported packing is only measured), measures, bonds and relaxes.
  /// `safe_point` is called after each compression stage, every 200 FIRE iterations of the final
  /// relaxations and after every relaxation step, when the State is complete; it may call
  /// write_checkpoint(), and throw to stop the run there.
  void run(const std::function<void()>& safe_point);
  /// The checkpoint of the run as it stands at a safe point, in dir/checkpoint.bin.
  void write_checkpoint() const;

  const GenerationSpec& spec() const { return spec_; }
  const Model& model() const { return m_; }
  const State& state() const { return s_; }
  std::size_t n() const { return n_; }
  const std::vector<double>& diameters() const { return ck_.diameters; }
  const std::array<double, 3>& box_m() const { return ck_.box_m; }
  double box_volume_m3() const { return ck_.box_m[0] * ck_.box_m[1] * ck_.box_m[2]; }
  double solid_volume_m3() const { return vsolid_; }
  double d50_m() const { return d50_; }
  const CompactionReport& report() const { return ck_.progress.rep; }
  const PackingDensity& packing_density() const { return pd_; }
  double bond_gap_m() const { return ck_.bond_gap_m; }
  /// Where a resumed run continues, for the command's message.
  std::string resume_point() const;
  /// The overlap and force bounds are met (after run).
  bool bounds_met() const;
  /// The run's wall time until now, the time before a resume included.
  double wall_s() const;

 private:
  /// The target box must be positive.
  void check_box() const;
  /// The checks of what was drawn or read against the box, and the packing cuboids.
  void check();
  void measure_and_bond();
  void relax(const std::function<void()>& safe_point);

  GenerationSpec spec_;
  std::string dir_;
  std::chrono::steady_clock::time_point started_;
  bool resumed_ = false;
  double wall_before_ = 0;
  Model m_;
  State s_;
  GenerationCheckpoint ck_;  // what a checkpoint keeps besides the State, kept current
  const CompactionProgress* at_ = &ck_.progress;  // the progress the current safe point saw
  std::size_t n_ = 0;
  double vsolid_ = 0, dmin_ = 0, dmax_ = 0, d50_ = 0;
  std::vector<std::array<double, 3>> cuboids_;
  PackingDensity pd_;
};

}  // namespace flexdem::specimen
