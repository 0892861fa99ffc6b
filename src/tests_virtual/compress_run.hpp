#pragma once
// What a compression run (tests_virtual/compression.hpp, or compression_static.hpp with
// test.solver = "static") holds besides the protocol: the spec it
// is told (app/compress_config.hpp reads it from the config), the beam, model and engine it sets
// up, the fit window's observer, the stress-strain series and the result record (result.json).
// `flexdem compress` (app/compress_command.cpp) is a thin command over it: it prepares the output
// directory, prints, and runs the plot script.
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "analysis/line_fit.hpp"
#include "core/model.hpp"
#include "core/state.hpp"
#include "integrate/time_step.hpp"
#include "step/engine.hpp"
#include "tests_virtual/compression.hpp"
#include "tests_virtual/compression_static.hpp"
#include "tests_virtual/specimen.hpp"
#include "tests_virtual/time_stepping.hpp"

namespace flexdem::compression {

/// Everything a compression run is told.
struct RunSpec {
  Spec test;
  virtual_test::SpecimenSpec specimen;
  std::array<double, 2> fit_window{0.3, 1.0};  // fractions of test.strain_max (nominal strain)
  double density_scale = 1;
  double viscous_damping_per_s = 0;
  double local_damping = 0;  // Model::local_damping [-]
  virtual_test::TimeStepping stepping;
  bool is_static = false;    // test.solver = "static": the protocol of compression_static.hpp
  StaticSpec static_solve;   // its increments and the solve's options
};

/// The points of the fit window (stress over extensometer strain, taken where the nominal strain
/// lies in the window), the quasi-static indicator over them, and the last stress recorded.
struct FitObserver {
  std::array<double, 2> window{0.3, 1.0};
  std::vector<double> eps, sigma;
  double ke_max = 0;       // largest kinetic / elastic energy among the points
  double stress_end_Pa = 0;
  void add(const Record& r, double strain_max);
};

/// What one run found; result.json holds the same values (and more).
struct Result {
  double E_Pa = 0, E_std_err_Pa = 0, E_voigt_Pa = 0, fit_r2 = 0;
  double kinetic_to_elastic_max = 0, stress_end_Pa = 0, dt_s = 0;
  bool quasi_static = false;
  std::int64_t steps = 0;
};

/// The modulus of a finished run (E is the slope of stress over gauge strain) and result.json's
/// text.
struct Summary {
  Result result;
  LineFit fit;
  std::string json;
};

class CompressRun {
 public:
  /// Loads the beam (density scaled), takes its Voigt bound, chooses the grips and gauges, and
  /// builds the model and engine, estimating dt for dt = "auto". Throws InputError naming the
  /// config's file when the beam is too short for grips and gauges.
  explicit CompressRun(const RunSpec& spec);
  CompressRun(const CompressRun&) = delete;
  CompressRun& operator=(const CompressRun&) = delete;

  /// The estimate behind dt = "auto" (empty for a given dt).
  const std::optional<TimeStepEstimate>& time_step_estimate() const { return estimate_; }
  const Model& model() const { return m_; }
  const State& state() const { return s_; }
  const Layout& layout() const { return lay_; }
  /// Time steps, or the increments of a static run.
  std::int64_t steps() const {
    return spec_.is_static ? static_increments(spec_.static_solve)
                           : loading_steps(spec_.test, lay_, m_.dt_s);
  }
  /// What the static solve did (a static run, once run).
  const quasi_static::StaticStats& static_stats() const { return static_stats_; }

  /// Runs the loading (the time steps, or the static increments), writing
  /// dir/stress_strain.csv; `each` (if set) sees every record after the series has it. Throws
  /// NumericalError when the integration turns unstable (analysis/energy_guard.hpp) or the static
  /// solve fails.
  void run(const std::string& dir, const std::function<void(const Record&)>& each);

  /// The result of the finished run; `wall_s` its wall time.
  Summary summarize(double wall_s, const std::string& version, const std::string& commit) const;

 private:
  RunSpec spec_;
  Model m_;
  State s_;
  virtual_test::Specimen specimen_;
  double E_voigt_Pa_ = 0, energy0_J_ = 0;
  Layout lay_;
  std::optional<Engine> engine_;  // (none in a static run)
  quasi_static::StaticStats static_stats_;
  std::optional<TimeStepEstimate> estimate_;
  FitObserver fit_;
};

}  // namespace flexdem::compression
