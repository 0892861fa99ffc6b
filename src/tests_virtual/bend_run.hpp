#pragma once
// A bending run (tests_virtual/bending.hpp): the spec it is told (app/bend_config.hpp reads it
// from the config), and what it keeps besides the engine State: the observers (fit-window points,
// fracture), everything a resumed run needs (its checkpoint sections), the outputs it writes as
// it goes (tests_virtual/bend_outputs.hpp), and the result record (result.json). The loading is
// solved by the solver test.solver names (tests_virtual/bend_solver.hpp). `flexdem bend`
// (app/bend_command.cpp) is a thin command over BendRun: it prepares the output directory,
// generates the specimen when asked to, writes the checkpoints the policy asks for, and prints.
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "analysis/line_fit.hpp"
#include "core/model.hpp"
#include "core/state.hpp"
#include "integrate/time_step.hpp"
#include "io/checkpoint.hpp"
#include "io/json_writer.hpp"
#include "scene/bond_strength.hpp"
#include "step/bond_breaks.hpp"
#include "tests_virtual/bend_solver.hpp"
#include "tests_virtual/bending.hpp"
#include "tests_virtual/bending_static.hpp"
#include "tests_virtual/specimen.hpp"
#include "tests_virtual/time_stepping.hpp"

namespace flexdem::bending {

/// Everything a bending run is told.
struct RunSpec {
  Spec test;
  bool is_static = false;        // test.solver = "static"
  StaticSpec static_solve;       // its increments, tolerances, linear solver, stop request
  virtual_test::SpecimenSpec specimen;
  std::array<double, 2> fit_window{0.3, 1.0};  // fractions of test.dz_max
  std::vector<double> snapshots{0.5, 1.0};     // fractions of test.dz_max, in increasing order
  double stop_drop = 0.3, stop_hold = 0.1;     // the end at a held force drop (FractureObserver)
  double density_scale = 1;
  double viscous_damping_per_s = 0;
  double local_damping = 0;  // Model::local_damping [-]
  virtual_test::TimeStepping stepping;  // the explicit solver's
};

/// The points of the fit window and the quasi-static indicator over them.
struct FitObserver {
  std::array<double, 2> window{0.3, 1.0};  // fractions of dz_max
  std::vector<double> dz_m, f_N;          // the points in the window
  double ke_max = 0;                      // largest kinetic / elastic energy among them
  /// Takes the record if it lies in the window and no bond has broken yet (E is the modulus of
  /// the undamaged beam).
  void add(const Record& r, double dz_max_m, bool broken);
};

/// With bond failure on (docs/failure.md): the peak of the force on the upper supports, the work
/// of the supports (trapezoid of F dz over every loading step), the first break, the
/// post-peak quasi-static indicator and the stop at a force drop.
struct FractureObserver {
  double f_max = 0, dz_at_f_max = 0, work = 0, f_prev = 0, dz_prev = 0;
  double first_break_dz = -1, first_x = 0, first_y = 0, first_z = 0;
  double n_broken = 0, ke_max_to_end = 0, stopped_by_drop = 0;
  double below_since_dz = -1;  // where the force last fell below the stop level, or -1
  double elastic_max = 0;      // largest elastic energy recorded so far [J]
  double dz_reached = 0;       // the furthest support position so far [m]
  /// Bonds broken in the last step, with the upper supports at dz.
  void on_breaks(const std::vector<BondBreak>& breaks, double dz_m);
  /// Every record: the post-peak indicator (kinetic over the largest elastic energy so far,
  /// since the elastic energy falls towards zero as the beam breaks).
  void on_record(const Record& r);
  /// After every loading step, with force f on the upper supports at dz: true when the test is
  /// over: bonds have broken and the force has stayed below stop_drop of its peak over a
  /// further stop_hold times the displacement at the peak (so a momentary dip, the beam
  /// springing off a support as a break releases a stress wave, does not end it).
  bool after_loading_step(double f_N, double dz_m, double stop_drop, double stop_hold);
  /// A static run's equilibrium (docs/static-fracture.md): the same bookkeeping, but the test is
  /// over at the first equilibrium after a break whose control force is below stop_drop of the
  /// peak: the cascade at the furthest support position has not arrested.
  bool after_equilibrium(double f_N, double dz_m, double stop_drop);
  /// After after_equilibrium said the test is over on a snap-back branch: whether the force the
  /// beam carries at dz_reached with the bonds it has now, solved there (f_at_reach_N), is below
  /// stop_drop of the peak too. The estimate is low where the curve is not a straight line
  /// through the origin: the supports' Hertz contacts soften a beam at a small deflection, and a
  /// grain stripped out of the bottom fibre takes the branch down to a tenth of the reach,
  /// where the secant of the intact 3e4 beam is 25 % below its value at the peak.
  bool confirm_end(double f_at_reach_N, double stop_drop);
  /// The force the beam would carry at the furthest support position reached (dz_reached, or
  /// dz when further) with the bonds it has now, from its force f at dz: f dz_reached / dz, the
  /// secant through the unloaded state (exact for a linear network; the supports' Hertz
  /// contacts make the intact reference beam's F/dz rise by 2.6 % from 1.4 to 6.4 um).
  double control_force_N(double f_N, double dz_m) const {
    const double reach = std::max(dz_reached, dz_m);
    return dz_m > 0 ? f_N * reach / dz_m : f_N;
  }
  std::vector<double> pack() const;
  void unpack(const std::vector<double>& v);

 private:
  void track(double f_N, double dz_m);  // the work and the peak, both ends' bookkeeping
};

/// Everything of a bending run besides the engine State that a resumed run needs: the
/// specimen's reference data, the protocol's progress, the observers and the output files'
/// bookkeeping. save/load write and read it as the "bend.*" checkpoint sections
/// (docs/file-formats.md).
struct RunState {
  std::array<double, 3> box_m{0, 0, 0};  // nominal [L, w, h]
  double E_voigt_Pa = 0, energy0_J = 0, support_length_m = 0, dt_s = 0;
  std::vector<double> ux0, uz0;  // [n] particle x and z at the start (displacements)
  Progress progress;
  FitObserver fit;
  FractureObserver fracture;
  bool failure = false;          // the run checks bond failure (fracture is kept)
  // Output bookkeeping: snapshots written, and the files' sizes at the checkpoint.
  std::size_t next_snap = 0;
  std::vector<double> pvd_times;
  std::vector<std::string> pvd_tags;
  std::int64_t csv_bytes = 0, net_bytes = 0, breaks_bytes = -1;  // -1: no breaks.csv
  double wall_s = 0;             // wall time of the run before this process
  void save(io::CheckpointWriter& w) const;
  /// Reads the sections; `n_particles` checks the displacement references.
  void load(const io::CheckpointReader& r, std::size_t n_particles);
};

/// What one bending run found; result.json holds the same values (and more).
struct Result {
  double E_Pa = 0, E_std_err_Pa = 0, E_voigt_Pa = 0, fit_r2 = 0, slope_N_per_m = 0;
  double kinetic_to_elastic_max = 0;
  bool quasi_static = false;
  double a_m = 0, span_m = 0, v_load_m_per_s = 0, kn_N_per_m3 = 0, kt_N_per_m3 = 0, rb_m = 0;
  double dt_s = 0, density_scale = 1, wall_time_s = 0;
  std::int64_t steps = 0;
  bool three_point = true;
  // With bond failure on (docs/failure.md); `fracture` false and the rest 0 otherwise.
  bool fracture = false;
  double F_max_N = 0, flexural_strength_Pa = 0, strain_at_peak = 0, work_of_fracture_J_per_m2 = 0;
  std::int64_t n_broken_bonds = 0;
};

/// The modulus and the fracture values of a finished run, and result.json's text. `extra`'s keys
/// (run facts: hash, timing) follow the modulus's and come before the fracture's.
struct Summary {
  Result result;
  LineFit fit;
  double sigma_f_Pa = 0, eps_peak = 0;
  std::string json;
};
struct SummaryInput {
  const Spec* spec;
  const RunState* run;
  const StrengthSpec* strength;
  double kn, kt, rb, density_scale;
  std::int64_t steps, n_broken;
  double fracture_energy_J, wall_s;
  std::string version, commit;
  io::JsonObject extra;
};
Summary summarize(const SummaryInput& in);

/// The values of a result.json that summarize wrote (a finished case of a resumed sweep).
/// Throws InputError when a key is missing.
Result read_result(const std::string& path);

class BendOutputs;

/// One bending run in an output directory, from the beam to the result record.
///
///   BendRun run(spec, dir, started);
///   resume ? run.resume(checkpoint) : run.load(generated);
///   run.start();                  // the model, the solver's time step
///   run.open_outputs(resume);
///   const SolverEnd end = run.run(safe_point, each);
///   const Summary sum = run.summarize(...);
class BendRun {
 public:
  /// `started`: when this process began the run (the wall time a checkpoint records counts from
  /// it).
  BendRun(const RunSpec& spec, std::string dir, std::chrono::steady_clock::time_point started);
  ~BendRun();
  BendRun(const BendRun&) = delete;
  BendRun& operator=(const BendRun&) = delete;

  /// A fresh run: the beam of the spec (`generated`: the file made for a specimen of source
  /// "generate"), density scaled, its Voigt bound, the supports, and the references of the
  /// displacements. Throws InputError, naming the config's file, for a span longer than the beam.
  void load(const std::string& generated);
  /// A resumed run: the State and the run's sections from its checkpoint, and the supports' shapes.
  /// Throws io::CheckpointError when they do not match the spec.
  void resume(const io::CheckpointReader& r);
  /// The model's contacts, damping and Verlet skin, and the solver's start (time step, engine).
  /// Returns the estimate when dt = "auto" was estimated now.
  std::optional<TimeStepEstimate> start();
  /// The outputs in the directory: new, or with `resume` cut back to the checkpoint and appended.
  void open_outputs(const io::CheckpointReader* resume);

  /// What to do at a safe point (a step boundary of the explicit loop).
  enum class SafePoint { go_on, checkpoint, checkpoint_and_stop };
  /// Runs approach and loading to the end of the test, a stop, or (on an MPI rank other than 0
  /// of a distributed static solve) the end of its share. `safe_point(step)` is asked after every
  /// explicit step; `each` (if set) sees every record after the run has handled it. Every file is
  /// closed when it returns. Throws NumericalError when the integration turns unstable.
  SolverEnd run(const std::function<SafePoint(std::int64_t step)>& safe_point,
                const std::function<void(const Record&)>& each);
  /// The result of the finished run; `wall_s` is its wall time in this process.
  Summary summarize(double wall_s, bool huge_pages, const std::string& version,
                    const std::string& commit) const;

  const RunSpec& spec() const { return spec_; }
  const Model& model() const { return m_; }
  const State& state() const { return s_; }
  const RunState& run_state() const { return run_; }
  const Progress& progress() const { return run_.progress; }
  /// Loading steps or increments of the whole test.
  std::int64_t steps() const;
  /// The command's first line (the beam, how it is loaded).
  std::string describe() const;
  /// The command's line on where the time went (after run).
  std::string report() const;
  /// "steps" or "increments".
  const char* step_name() const;
  /// The run's wall time by the end of run(), the time before a resume included.
  double wall_s() const;
  /// The count the checkpoint policy's steps are: the explicit run's steps, a static run's
  /// equilibria solved (its safe points lie between equilibria), by now.
  std::int64_t checkpoint_step() const;

 private:
  void on_record(const Record& r);
  /// Whether the record at dz is the first at or past the next of test.snapshots.
  bool snapshot_due(double dz_m) const;
  /// DIR/checkpoint.bin of the state and the run; with `static_progress` (a static run with
  /// failure) its sections too.
  void write_checkpoint(const quasi_static::BreakingProgress* static_progress = nullptr);
  RunFacts facts(bool huge_pages) const;

  RunSpec spec_;
  std::string dir_;
  std::chrono::steady_clock::time_point started_;
  Model m_;
  State s_;
  RunState run_;
  std::unique_ptr<Solver> solver_;
  std::unique_ptr<BendOutputs> out_;
  bool resumed_ = false;
  std::optional<quasi_static::BreakingProgress> static_resume_;  // a resumed static fracture's
  std::int64_t static_equilibria_ = 0;  // at the last safe point
  double wall_before_ = 0;  // wall time of the run before this process
  std::chrono::steady_clock::time_point t_load_, t_end_;
  std::int64_t step_at_start_ = 0;
  std::function<void(const Record&)> each_;
};

}  // namespace flexdem::bending
