#pragma once
// The engine: owns the scratch workspace and runs steps on a (Model, State) pair.
#include <cstdint>
#include <functional>

#include "core/model.hpp"
#include "core/state.hpp"
#include "integrate/power_sums.hpp"
#include "step/workspace.hpp"

namespace flexdem {

/// Wall time spent per stage [s], accumulated while timing is enabled (benchmarks).
struct StageTimes {
  double integrate = 0, neighbors = 0, contacts = 0, bonds = 0, gather = 0, supports = 0;
  double total() const { return integrate + neighbors + contacts + bonds + gather + supports; }
};

/// Each particle's partners in intact bonds of every law (storage indices): the pairs the
/// contact list leaves out. A broken bond's pair is an ordinary contact candidate (spec §8).
Partners intact_bond_partners(const State& s);

class Engine {
 public:
  /// Prepares the workspace and evaluates the forces of the initial state (no history advance),
  /// so the first half-kick of velocity Verlet uses F(t0).
  Engine(const Model& model, State& state);
  /// For a state restored from a checkpoint (io::load_state): its forces, Verlet list, reference
  /// positions and history are used as they are; nothing is rebuilt or re-evaluated, so the next
  /// step is bit-identical to the one the interrupted run would have taken.
  struct Resume {};
  Engine(const Model& model, State& state, Resume);

  /// One time step; the list of stages is in engine.cpp, Engine::step.
  void step();
  /// Runs n steps, calling `after_step` (if set) after each.
  void run(std::int64_t n, const std::function<void(const State&)>& after_step = {});

  /// Switches every particle between contact radius (true) and physical radius (false); the
  /// neighbour list is rebuilt at the next force evaluation (spec §4.5).
  void set_use_contact_radius(bool on);
  /// Call after bonds were added or removed or their parameters changed, or particles added:
  /// rebuilds derived topology and re-evaluates forces without advancing history.
  void refresh();

  const Model& model() const { return model_; }
  State& state() { return state_; }
  const State& state() const { return state_; }
  const Workspace& workspace() const { return ws_; }
  /// Bonds broken at the end of the last step, in bond order (empty without failure).
  const std::vector<BondBreak>& last_breaks() const { return ws_.breaks; }
  /// FIRE's sums over the state at the end of each step (integrate/power_sums.hpp), made by the
  /// second half-kick while on (off by default).
  void enable_power_sums(bool on) { power_on_ = on; }
  const PowerSums& power_sums() const { return power_; }
  /// Stage timing (off by default; costs a clock read per stage when on).
  void enable_timing(bool on) { timing_ = on; }
  const StageTimes& stage_times() const { return times_; }

 private:
  void compute_forces(double dt_hist);
  /// Workspace parts that follow from the bond list alone: partner lists (Verlet exclusions),
  /// segments (bond sums) and the shared parameters. Called whenever the bond list may change.
  void derive_bond_topology();
  /// The Verlet exclusions alone: the partner lists of the intact bonds.
  void derive_bond_exclusions();
  void check_finite() const;

  const Model& model_;
  State& state_;
  Workspace ws_;
  // max |x - ref|^2 [m^2] the step's drift measured for the neighbour check, -1 when none (the
  // check then reads the particles itself).
  double ref_d2_max_ = -1;
  bool timing_ = false;
  StageTimes times_;
  bool power_on_ = false;
  PowerSums power_;
};

}  // namespace flexdem
