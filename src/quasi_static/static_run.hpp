#pragma once
// A quasi-static test as a sequence of equilibria: the run that every static protocol shares
// (ARCHITECTURE.md, "The static path"). It owns the distribution: the layout of the rows over
// the MPI ranks, each rank's slab of the beam in a distributed run (slab.hpp), the tangent
// inverse (tangent_inverse.hpp), the reductions of reactions and energies over the ranks, the
// slab's drift check and the gathers of the whole state for records. A protocol says only how
// its supports or grips move per increment, what it records, and what its residual is measured
// against (StaticProtocol below).
//
// A protocol loads by a level (the bending test: the upper support's travel dz [m]; compression:
// each grip's travel), with increments at the levels level(0) < level(1) < ... Increment k
// (0 .. protocol.increments()):
//   1. protocol.move(level(k)): the supports' positions in the working state;
//   2. the predictor: increment k-1's displacements times protocol.predictor_ratio(k) (k >= 2),
//      zero before; a new System of the committed state;
//   3. protocol.start(k, from, to, q): the prescribed particles' displacements (a grip's
//      travel), any start of the protocol's own (the bending test's rigid settle);
//   4. the equilibrium (newton.hpp), where protocol.solved(k);
//   5. commit: positions and histories advance, the reactions and energies are summed over the
//      ranks;
//   6. protocol.record(point) on every rank, with the whole state gathered onto rank 0 where
//      protocol.wants_state(level) (always at the last increment).
// Prescribed particles (Motion::prescribed) keep the displacement step 3 gives them.
//
// With bond failure (protocol.breaks_bonds(); docs/static-fracture.md) the run is a sequence of
// equilibria and break events. An increment whose equilibrium has a bond past its strength
// (failure ratio >= 1, break_events.hpp) is cut back to the level at which the most critical
// bond reaches ratio 1 (within break_tolerance): that equilibrium is committed and recorded, the
// bonds at ratio >= 1 - break_tolerance break (most critical first), and the beam is solved
// again at the same level. While bonds stand past their strength there, the level is lowered
// to where the most critical of them is at ratio 1 and the next break happens there: the
// sequentially linear analysis of Rots (2001), the load scaling of random-fuse networks (de
// Arcangelis, Redner and Herrmann 1985), here on the nonlinear equilibrium. A path along which
// the level falls is the snap-back branch. Loading resumes from the first level at which no
// bond is past its strength, and the run ends at the last increment or where
// protocol.finished() says so.
#include <chrono>
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"
#include "io/checkpoint.hpp"
#include "quasi_static/layout.hpp"
#include "quasi_static/break_events.hpp"
#include "quasi_static/elastic_path.hpp"
#include "quasi_static/newton.hpp"
#include "quasi_static/slab.hpp"
#include "quasi_static/system.hpp"
#include "quasi_static/tangent_inverse.hpp"

namespace flexdem::quasi_static {

struct StaticOptions {
  std::string linear_solver = "auto";       // tangent_inverse.hpp
  double linear_rtol = 1e-6;                // relative residual of an iterative linear solve
  std::size_t direct_max_particles = 2000;  // "auto": cholesky up to this size
  std::string petsc_options;                // extra PETSc options ("-ksp_monitor ...")
  double tolerance = 1e-8;                  // Newton residual over the protocol's reference force
  int max_iterations = 60;                  // Newton iterations per increment
  bool remove_drift = true;                 // hold the rigid modes (drift_modes.hpp)
  double contact_margin_m = 0;              // candidate unbonded pairs (system.hpp)
  double max_approach_m = 0;                // a step grows no support overlap by more (newton.hpp)
  std::function<bool()> stop_requested;     // asked before each Newton iteration
  // Bond failure: the largest failure ratio at a break event's level is 1 within this, and the
  // bonds at ratio >= 1 - break_tolerance there break together (break_events.hpp).
  double break_tolerance = 1e-6;
  int max_break_solves = 60;                // solves to find one event's level
  // Bond failure: the equilibria before the first break, shared with the runs of other strength
  // draws on the same specimen and model (elastic_path.hpp); null: every run solves its own.
  std::shared_ptr<ElasticPath> elastic_path;
};

struct StaticStats {
  int increments = 0;               // recorded, increment 0 (the state as given) included
  int newton_iterations = 0;        // summed over every solve (a break search's trials too)
  int linear_iterations = 0;        // Krylov iterations summed (substitutions with a factor)
  int factorizations = 0;           // factors or multigrid set-ups made
  double residual_rel = 0;          // the largest final residual of any increment
  double solve_wall_time_s = 0;     // evaluation, assembly and linear solves
  double assembly_s = 0, linear_s = 0, evaluation_s = 0;
  std::string linear_solver;        // the method used ("auto" resolved)
  int ranks = 1;
  // The most particles any rank held during the solve: its slab's owned particles and ghosts
  // with MPI and an iterative method, every particle otherwise.
  std::size_t particles_held_max = 0;
  // Unbonded pairs within the contact margin of touching (the solver's contact candidates) at
  // the last increment, over the whole beam: the same on any number of processes.
  std::size_t contact_candidates = 0;
  // With bond failure: equilibria solved (every trial level of the event searches included),
  // break events and the largest failure ratio left at an event's level minus 1.
  int equilibria = 0;
  int break_events = 0;
  double break_ratio_error = 0;
  int equilibria_reused = 0;        // taken from StaticOptions::elastic_path instead of solved
};

/// Thrown by StaticRun::run when StaticOptions::stop_requested asked it to stop, in increment
/// `increment` of `total` (the increments before it are recorded).
struct StaticStopped : std::runtime_error {
  StaticStopped(int increment, int total, bool checkpointed = false);
  int increment, total;
  bool checkpointed;  // at a safe point, after the protocol wrote a checkpoint (bond failure)
};

/// Where a static run with bond failure stands at a committed equilibrium where it may stop and
/// go on later (a safe point): with the State, all it needs to go on (StaticRun::run's
/// `resume`). A checkpoint keeps it in the sections "static.*" (save / load_breaking_progress).
struct BreakingProgress {
  int increment = 1;         // the increment the loading goes on with
  double level = 0;          // the committed level
  double highest_level = 0;  // the highest level reached so far (the branch of later points)
  bool after_break = false;  // the committed equilibrium follows a break event: the next step
                             // judges the bonds there (arrest, next event or snap-back)
  StaticStats stats;         // so far (its counts and times; linear_solver and ranks are the run's)
  std::size_t broken = 0;    // bonds broken by the run so far
};
void save(io::CheckpointWriter& w, const BreakingProgress& p);
/// Throws io::CheckpointError when a section is missing or malformed.
BreakingProgress load_breaking_progress(const io::CheckpointReader& r);

class StaticRun;

/// A recorded equilibrium: where on the loading path it lies.
struct StaticPoint {
  enum Kind {
    at_increment, // an increment's level, no bond past its strength
    at_break,     // a break event's level, before its bonds break (the most critical at ratio 1)
    after_break,  // the same level, solved again after the event's bonds broke
  };
  enum Branch {
    loading,      // at or above the highest level reached so far
    snap_back,    // below it: the path had to lower the load level to stay in equilibrium
  };
  int increment = 0;     // the increment it belongs to (the last level of the grid passed)
  double level = 0;      // the protocol's load level
  int events = 0;        // break events so far (this one included)
  std::size_t broken = 0;  // bonds broken in the run so far
  Kind kind = at_increment;
  Branch branch = loading;
  int equilibria = 0;    // equilibria solved so far, this one included
  double highest_level = 0;  // the highest level reached so far, this one included
};
const char* to_string(StaticPoint::Kind k);
const char* to_string(StaticPoint::Branch b);

/// What a quasi-static test is, for the run: one protocol file per test
/// (tests_virtual/bending_static.cpp, tests_virtual/compression_static.cpp).
class StaticProtocol {
 public:
  virtual ~StaticProtocol() = default;
  /// The increments after increment 0.
  virtual int increments() const = 0;
  /// The load level of increment k (increasing in k).
  virtual double level(int k) const = 0;
  /// Step 1: the supports' positions for the load level (run.working().bodies).
  virtual void move(double level, StaticRun& run) { (void)level, (void)run; }
  /// The predictor of increment k >= 2: the last increment's displacements times this.
  virtual double predictor_ratio(int k) const = 0;
  /// Step 3: the prescribed particles' displacements in q ([6 n] over the particles held) for
  /// the way from the committed level `from` to `to` (in increment k), and whatever else the
  /// protocol starts a solve from.
  virtual void start(int k, double from, double to, StaticRun& run, std::vector<double>& q) {
    (void)k, (void)from, (void)to, (void)run, (void)q;
  }
  /// Whether increment k is solved (else recorded as it stands).
  virtual bool solved(int k) const { return k > 0; }
  /// The force increment k's residual is measured against, from an evaluation.
  virtual double reference_N(const Evaluation& ev, const StaticRun& run) const = 0;
  /// The loading time an explicit run would have reached at the level [s].
  virtual double time_s(double level) const = 0;
  /// Where the level is, for messages ("dz = 1.25 um").
  virtual std::string where(double level) const = 0;
  /// Whether the record at the level needs the whole state on rank 0 (asked on rank 0).
  virtual bool wants_state(double level) const { (void)level; return false; }
  /// Step 6, on every rank (collective measurements are allowed; only rank 0 writes:
  /// run.writes()).
  virtual void record(const StaticPoint& point, StaticRun& run) = 0;

  // ---- Bond failure (static_run.hpp above) ----
  /// Whether bonds break (some intact bond has a finite strength).
  virtual bool breaks_bonds() const { return false; }
  /// The force a break record carries (bending: the upper support's) at the committed state.
  virtual double force_N(const StaticRun& run) const { (void)run; return 0; }
  /// The bonds of one break event, in the order they broke (on every rank), after the record of
  /// the event's equilibrium (StaticPoint::at_break).
  virtual void broke(const std::vector<StaticBreak>& breaks, StaticRun& run) {
    (void)breaks, (void)run;
  }
  /// After each record: whether the test is over (bending: the force has fallen below
  /// test.stop_drop of its peak after bonds broke). Collective answers only (every rank); it may
  /// ask run.body_forces_at (collective) for the force at another level.
  virtual bool finished(const StaticPoint& point, StaticRun& run) {
    (void)point, (void)run;
    return false;
  }
  /// At each safe point (every rank): the protocol may write a checkpoint of run.whole() (the
  /// whole state on rank 0 inside run.with_whole) with `progress`. Returns whether the run stops
  /// there (the run then throws StaticStopped with checkpointed = true). Collective answers only.
  virtual bool safe_point(const BreakingProgress& progress, StaticRun& run) {
    (void)progress, (void)run;
    return false;
  }
};

class StaticRun {
 public:
  /// A run on (m, s). On more than one MPI process with an iterative method the run is
  /// distributed: each rank takes its slab of `s` and `s` is emptied of its particles, bonds and
  /// candidates on every rank; its bodies, step, time and energies stay current. `s` is whole
  /// again on rank 0 (only) in the records that ask for it and when run() returns.
  StaticRun(const Model& m, State& s, const StaticOptions& opt);
  ~StaticRun();
  StaticRun(const StaticRun&) = delete;
  StaticRun& operator=(const StaticRun&) = delete;

  /// Runs the protocol. `resume` (bond failure only): go on from a safe point of an earlier run,
  /// whose committed state `s` is (the increment 0 not solved or recorded again).
  StaticStats run(StaticProtocol& protocol, const BreakingProgress* resume = nullptr);

  // ---- For protocols ----
  /// The whole state: bodies, step, time and energies current on every rank; its particles on
  /// rank 0 where the record asked for them (always when not distributed).
  State& whole() { return s_; }
  const State& whole() const { return s_; }
  /// The state the solve works on: the slab's, or the whole one.
  State& working() { return slab_ ? slab_->state : s_; }
  const State& working() const { return slab_ ? slab_->state : s_; }
  const Layout& layout() const { return slab_ ? slab_->layout : layout_; }
  bool writes() const;  // rank 0: the one that records and writes
  /// The state a protocol measures in record(): in a distributed run the slab's state, of which
  /// this rank owns the particles with owned(a) (the whole state after the last increment, on
  /// rank 0); else the whole state, every particle owned.
  const State& measured() const { return slab_ ? slab_->state : s_; }
  bool owned(std::size_t a) const { return !slab_ || slab_->layout.owned[a] != 0; }
  /// The sum over the owned particles of measured() of f(a), over the ranks (collective).
  template <class F>
  double sum_owned(F&& f) const {
    const std::size_t n = measured().particles.size();
    double v = 0;
    for (std::size_t a = 0; a < n; ++a)
      if (owned(a)) v += f(a);
    return reduce_sum(v);
  }
  /// The net load component c (0..5) on the owned particles at the trial increment q of the
  /// current System, over the ranks (a protocol's start).
  double net_load(const std::vector<double>& q, int c) const;
  /// The mean pair stiffness of increment 0 (a protocol's force scale).
  const MeanPairStiffness& stiffness() const { return stiffness_; }
  /// In a protocol's finished() during a run with bond failure: the forces [N] on the bodies
  /// (what commit puts in bodies[b].force, over every rank) at an equilibrium of the committed
  /// bonds at `level`, solved from the committed state and not committed, nothing broken, nothing
  /// recorded; it counts as an equilibrium solved. Collective.
  std::vector<Vec3> body_forces_at(double level);
  /// Calls f on every rank with the whole state in whole() on rank 0 (a distributed run gathers
  /// it first and lets it go after; collective).
  void with_whole(const std::function<void()>& f);

 private:
  double reduce_sum(double v) const;
  void sync();
  void gather_into_whole();

  // One equilibrium: the supports at `to`, a new System of the committed state (at `from`), the
  // protocol's start and Newton from the predictor in q (the equilibrium's displacements on
  // return). `solve` false: evaluated as it stands.
  NewtonResult solve_at(StaticProtocol& p, int k, double from, double to, std::vector<double>& q,
                        bool solve);
  // Takes the current System's increment q into the committed state, with the statistics of nr.
  void commit_at(StaticProtocol& p, int k, double level, const std::vector<double>& q,
                 const NewtonResult& nr);
  // The protocol's record of the committed state, the whole state gathered where it asks.
  void record_at(StaticProtocol& p, const StaticPoint& point);
  StaticStats run_breaking(StaticProtocol& p, const BreakingProgress* resume);
  void set_up_solve();
  // The last record (when `record`): the solver's memory freed and the whole state gathered.
  void finish(StaticProtocol& p, const StaticPoint& point, bool record = true);
  // A System of the committed state with the supports at the level (no solve).
  void system_at(StaticProtocol& p, double level);
  // commit_at, and the supports' work on the beam into the energy (bond failure).
  void commit_with_work(StaticProtocol& p, int k, double level, const std::vector<double>& q,
                        const NewtonResult& nr);
  // The debris flags of the System options (SystemOptions::debris) from the committed bonds:
  // each rank judges the particles it owns (all of whose bonds its slab holds), and every rank
  // hears the verdicts, so that a ghost's contacts are what its owner's are (collective).
  void mark_debris();
  // An equilibrium of the committed bonds at a level, with its failure ratios.
  struct Trial {
    double level = 0;
    std::vector<double> q;
    Ratios ratios;
    double max_ratio = 0;
    NewtonResult nr;
  };
  Trial trial_at(StaticProtocol& p, int k, double from, double level, std::vector<double> q);
  // The level between lo (largest ratio < 1) and hi (>= 1) where the largest ratio is 1.
  Trial find_break(StaticProtocol& p, int k, double from, Trial lo, Trial hi);

  NewtonOptions no_;
  SystemOptions so_;
  bool debug_ = false;           // FLEXDEM_NEWTON_DEBUG: where each solve's time goes
  std::size_t broken_ = 0;       // bonds broken in this run
  std::function<std::vector<Vec3>(double)> probe_;  // body_forces_at, while run_breaking runs
  bool on_elastic_path_ = false;  // the next solve_at is one of the elastic path's (elastic_path.hpp)
  bool breaking_ = false;           // in run_breaking
  bool left_elastic_path_ = false;  // a solve off the elastic path has been made (new_inverse)
  std::vector<double> x0_, y0_, z0_;  // [n held] the particles' positions the inverse is made from
  double r_mean_ = 0;                 // their mean radius [m]
  void new_inverse();                 // inverse_ made afresh
  std::vector<BodyState> bodies_c_;  // the supports at the last committed equilibrium

  const Model& m_;
  State& s_;
  StaticOptions opt_;
  Layout layout_;                  // of the whole state (not distributed)
  std::optional<Slab> slab_;       // a distributed run's share
  std::unique_ptr<TangentInverse> inverse_;
  std::optional<System> sys_;      // the current increment's
  MeanPairStiffness stiffness_;
  StaticStats stats_;
  double slack_m_ = 0;             // the ghosts' slack along x
  std::chrono::steady_clock::time_point wall0_;  // the run's start (its set-up included)
};

}  // namespace flexdem::quasi_static
