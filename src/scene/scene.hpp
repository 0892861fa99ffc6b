#pragma once
// A scene: what the run config of `flexdem run` describes (read from it by app/scene_config.hpp,
// whose schema docs/config.md is generated from), turned into a Model and an initial State.
#include <cstdint>
#include <string>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"
#include "scene/bond_strength.hpp"
#include "scene/bonding.hpp"
#include "scene/lattice.hpp"

namespace flexdem {

/// Run control read from [run] and [output].
struct RunControl {
  std::int64_t steps = 0;          // steps to run; -1: from duration_s once dt is known
  double duration_s = 0;           // simulated time to run when > 0
  bool dt_auto = true;
  double dt_safety = 0.3;
  double overlap_ref = 0.01;       // Hertz stiffness reference overlap (fraction of the radius)
  double radius_switch_time_s = 0; // contact radii until this time, physical radii after
  std::int64_t series_every = 100; // steps between rows of series.csv
  std::int64_t vtk_every = 0;      // steps between VTK snapshots (0: first and last only)
  int threads = 0;                 // 0: OpenMP default
  std::uint64_t seed = 1;
};

/// A rigid body of the scene: its shape and where it starts, moving at its prescribed velocity.
struct SceneBody {
  BodyShape shape;
  Vec3 position, velocity;
};

/// Everything build_scene needs; `source_name` (the config's file) names it in messages.
struct SceneSpec {
  std::string source_name;
  Material material;
  double restitution = 0.9, friction = 0.5;  // particle-particle contacts (spec §2)
  std::vector<SceneBody> bodies;
  bool from_file = false;      // particles from `particles_file`, else from `lattice`
  std::string particles_file;
  LatticeSpec lattice;         // its shell and seed set; the density is the material's
  std::string bond_rule = "contact_radius";  // bond.create: contact_radius | gap | none
  BondSpec bond;
  bool bond_hertz = true;
  StrengthSpec strength;
  bool assign_strengths = true;  // false: a state file keeps its strengths
  std::uint64_t strength_seed = 1;
  bool skin_auto = true;         // 0.2 x the median radius
  double skin_m = 0;
  double viscous_damping_per_s = 0;
  double dt_s = 0;               // with run.dt_auto false
  RunControl run;
};

struct Scene {
  Model model;
  State state;
  RunControl run;
  std::string description;
};

/// Builds the scene. Throws InputError, naming the config's file, for what a config cannot show
/// wrong alone: no particles, strengths from a file that is not a state file.
Scene build_scene(const SceneSpec& spec);

}  // namespace flexdem
