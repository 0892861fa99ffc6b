#pragma once
// A scene: the config of `flexdem run` turned into a Model and an initial State. The schema here
// is the single source of truth for the run config; docs/config.md is generated from it.
#include <cstdint>
#include <string>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"
#include "io/config.hpp"

namespace flexdem {

/// Run control read from [run] and [output].
struct RunControl {
  std::int64_t steps = 0;          // steps to run
  bool dt_auto = true;
  double dt_safety = 0.3;
  double overlap_ref = 0.01;       // Hertz stiffness reference overlap (fraction of the radius)
  double radius_switch_time_s = 0; // contact radii until this time, physical radii after
  std::int64_t series_every = 100; // steps between rows of series.csv
  std::int64_t vtk_every = 0;      // steps between VTK snapshots (0: first and last only)
  int threads = 0;                 // 0: OpenMP default
  std::uint64_t seed = 1;
};

struct Scene {
  Model model;
  State state;
  RunControl run;
  std::string description;
};

/// Schema of the run config (`flexdem run`, `flexdem demo`).
cfg::Schema scene_schema();

/// Builds the scene from a validated config. Throws cfg::ConfigError for inconsistencies the
/// schema cannot see (e.g. a cylinder without radius), naming the file and key.
Scene build_scene(const cfg::Config& c);


}  // namespace flexdem
