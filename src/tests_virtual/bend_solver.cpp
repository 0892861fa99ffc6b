#include "tests_virtual/bend_solver.hpp"

#include <algorithm>
#include <type_traits>

#include <fmt/format.h>

#include "analysis/energy.hpp"
#include "core/parallel.hpp"
#include "io/checkpoint_state.hpp"
#include "quasi_static/petsc_env.hpp"
#include "step/engine.hpp"
#include "tests_virtual/bend_run.hpp"

namespace flexdem::bending {

namespace {

std::string beam_line(const Spec& t, const State& s) {
  return fmt::format("flexdem bend: {} particles, {} bonds; {}-point bending, L = {:.4g} mm, a = "
                     "{:.4g} mm, ",
                     s.particles.size(), s.bonds.size(), t.three_point() ? 3 : 4, t.span_m * 1e3,
                     t.a_m * 1e3);
}

/// Velocity Verlet at the loading speed (tests_virtual/bending.hpp).
class ExplicitSolver final : public Solver {
 public:
  explicit ExplicitSolver(const RunSpec& spec) : spec_(spec) {}

  std::optional<TimeStepEstimate> start(Model& m, State& s, double& dt_s, double& energy0_J,
                                        bool resumed) override {
    std::optional<TimeStepEstimate> est;
    if (resumed) {
      engine_.emplace(m, s, Engine::Resume{});  // dt and the energy at the start: checkpoint's
    } else {
      engine_.emplace(m, s);
      est = virtual_test::set_time_step(spec_.stepping, m, s);
      dt_s = m.dt_s;
      // Energy the beam holds before the test (kinetic plus elastic, e.g. bonds balancing the
      // Hertz force of overlapping bonded spheres, released when contact.bonded_hertz = false).
      update_energy(m, s);
      energy0_J = s.energy.total();
    }
    // A clock read per stage: the result says where the time goes.
    engine_->enable_timing(true);
    return est;
  }
  std::int64_t steps(const Model& m) const override {
    return loading_steps(spec_.test, m.dt_s);
  }
  bool checks_failure() const override { return engine_->workspace().bond_failure; }
  std::size_t broken_bonds(const State& s) const override { return s.bonds.broken(); }
  const char* step_name() const override { return "steps"; }
  std::string describe(const Model& m, const State& s) const override {
    const Spec& t = spec_.test;
    return beam_line(t, s) +
           fmt::format("v = {:.3g} mm/s to {:.3g} um; dt = {:.4g} s ({} loading steps) on {} "
                       "thread(s)\n",
                       t.v_load_m_s * 1e3, t.dz_max_m * 1e6, m.dt_s, steps(m), parallel::threads());
  }
  SolverEnd run(Model& m, State& s, Progress& progress, const SolverHooks& hooks) override {
    SolverEnd end;
    bending::run(
        spec_.test, m, s, *engine_, spec_.stepping.record_every, hooks.record, progress,
        [&](const Progress& pr) {
          const bool go_on = hooks.after_step(pr, engine_->last_breaks());
          if (!go_on) end.kind = SolverEnd::stopped;
          return go_on;
        },
        hooks.finished);
    return end;
  }
  io::JsonObject result_keys(const State& s, const RunFacts& f) const override {
    const StageTimes& st = engine_->stage_times();
    io::JsonObject stages;
    stages.fixed("integrate", st.integrate, 3).fixed("neighbors", st.neighbors, 3);
    stages.fixed("contacts", st.contacts, 3).fixed("bonds", st.bonds, 3);
    stages.fixed("gather", st.gather, 3).fixed("supports", st.supports, 3);
    stages.fixed("drift_records_other", other_s(f), 3);
    io::JsonObject j;
    j.text("solver", "explicit");
    j.text("state_hash", fmt::format("{:016x}", io::state_bits_hash(s)));
    j.fixed("steps_wall_time_s", f.loop_wall_s, 3);
    j.fixed("steps_per_s", static_cast<double>(f.loop_steps) / f.loop_wall_s, 1);
    j.integer("threads", parallel::threads()).boolean("huge_pages", f.huge_pages);
    j.object("stage_seconds", stages);
    return j;
  }
  std::string report(const State&, const RunFacts& f) const override {
    const StageTimes& st = engine_->stage_times();
    const double w = f.loop_wall_s;
    return fmt::format("time per step {:.1f} us on {} thread(s): integrate {:.0f} %, neighbours "
                       "{:.0f} %, contacts {:.0f} %, bonds {:.0f} %, gather {:.0f} %, supports and "
                       "damping {:.0f} %, drift removal, records and other {:.0f} %\n",
                       1e6 * w / static_cast<double>(f.loop_steps), parallel::threads(),
                       100 * st.integrate / w, 100 * st.neighbors / w, 100 * st.contacts / w,
                       100 * st.bonds / w, 100 * st.gather / w, 100 * st.supports / w,
                       100 * other_s(f) / w);
  }

 private:
  // The loop's time outside the engine's stages: drift removal, records, outputs.
  double other_s(const RunFacts& f) const {
    return std::max(0.0, f.loop_wall_s - engine_->stage_times().total());
  }
  const RunSpec& spec_;
  std::optional<Engine> engine_;
};

/// Static equilibria per load increment (tests_virtual/bending_static.hpp).
class StaticSolver final : public Solver {
 public:
  explicit StaticSolver(const RunSpec& spec) : spec_(spec) {}

  std::optional<TimeStepEstimate> start(Model& m, State& s, double& dt_s, double& energy0_J,
                                        bool resumed) override {
    // No time steps: the records carry the time an explicit run at test.v_load would reach.
    m.dt_s = 0;
    dt_s = 0;
    if (!resumed) {  // (a resumed run's energy at the start is its checkpoint's)
      update_energy(m, s);
      energy0_J = s.energy.total();
    }
    // The distributed form leaves `s` without its bonds between snapshots
    // (tests_virtual/bending_static.hpp): the count is the specimen's plus the run's breaks.
    broken_ = s.bonds.broken();
    s.bonds.for_each([&](const auto& b) {
      using L = typename std::decay_t<decltype(b)>::Law;
      if constexpr (L::can_fail) failure_ = failure_ || L::failure_possible(b);
    });
    return {};
  }
  std::int64_t steps(const Model&) const override { return static_increments(spec_.static_solve); }
  bool checks_failure() const override { return failure_; }
  std::size_t broken_bonds(const State&) const override { return broken_; }
  const char* step_name() const override { return "increments"; }
  std::string describe(const Model& m, const State& s) const override {
    return beam_line(spec_.test, s) +
           fmt::format("quasi-static to {:.3g} um in {} increments (Newton, linear solver {}) on "
                       "{} process(es)\n",
                       spec_.test.dz_max_m * 1e6, steps(m), spec_.static_solve.solve.linear_solver,
                       quasi_static::mpi_size());
  }
  SolverEnd run(Model& m, State& s, Progress& progress, const SolverHooks& hooks) override {
    StaticSpec ss = spec_.static_solve;
    ss.wants_state = hooks.wants_state;
    ss.failure = failure_;
    ss.on_breaks = [&](const std::vector<quasi_static::StaticBreak>& b) {
      broken_ += b.size();
      if (hooks.static_breaks) hooks.static_breaks(b);
    };
    ss.finished = hooks.finished;
    ss.confirm_end = hooks.static_confirm_end;
    if (failure_) {
      // Checkpoints at the safe points between equilibria; a SIGINT or SIGTERM is heard there
      // (the checkpoint policy asks for it) rather than inside a Newton solve.
      ss.safe_point = hooks.static_safe_point;
      ss.write_checkpoint = hooks.write_static_checkpoint;
      ss.resume = hooks.static_resume;
      if (ss.safe_point) ss.solve.stop_requested = nullptr;
    }
    try {
      stats_ = run_static(spec_.test, ss, m, s, progress, hooks.record);
    } catch (const StaticStopped& e) {
      if (quasi_static::mpi_rank() != 0) return {SolverEnd::elsewhere};
      return {SolverEnd::stopped, e.checkpointed, e.increment, e.total};
    }
    // Rank 0 records and writes; here `s` may hold no particles (a distributed run).
    if (quasi_static::mpi_rank() != 0) return {SolverEnd::elsewhere};
    return {};
  }
  io::JsonObject result_keys(const State& s, const RunFacts& f) const override {
    const StaticStats& t = stats_;
    io::JsonObject solve;
    solve.fixed("evaluation", t.evaluation_s, 3).fixed("assembly", t.assembly_s, 3);
    solve.fixed("linear", t.linear_s, 3);
    io::JsonObject j;
    j.text("solver", "static").integer("increments", t.increments - 1);
    j.integer("newton_iterations", t.newton_iterations).text("linear_solver", t.linear_solver);
    j.integer("linear_iterations", t.linear_iterations).integer("factorizations", t.factorizations);
    j.real_or_null("residual_rel", t.residual_rel, 4);
    j.fixed("solve_wall_time_s", t.solve_wall_time_s, 3).object("solve_seconds", solve);
    j.integer("processes", t.ranks).integer("particles_held_max", t.particles_held_max);
    j.integer("contact_candidates", t.contact_candidates).boolean("huge_pages", f.huge_pages);
    if (failure_) {
      j.integer("break_events", t.break_events).integer("equilibria", t.equilibria);
      j.integer("equilibria_reused", t.equilibria_reused);
      j.real("break_tolerance", spec_.static_solve.solve.break_tolerance, 6);
      j.real("break_ratio_error_max", t.break_ratio_error, 4);
    }
    j.text("state_hash", fmt::format("{:016x}", io::state_bits_hash(s)));
    return j;
  }
  std::string report(const State& s, const RunFacts&) const override {
    const StaticStats& t = stats_;
    return fmt::format(
        "static solve: {} increments, {} Newton iterations, largest residual {:.2g} of the "
        "support force; {:.2f} s (evaluation {:.2f} s, assembly {:.2f} s, linear solves {:.2f} s: "
        "{}, {} iterations, {} factorisation(s)) on {} process(es){}{}\n",
        t.increments - 1, t.newton_iterations, t.residual_rel, t.solve_wall_time_s,
        t.evaluation_s, t.assembly_s, t.linear_s, t.linear_solver, t.linear_iterations,
        t.factorizations, t.ranks,
        failure_ ? fmt::format("; {} break events, {} equilibria solved{}", t.break_events,
                               t.equilibria,
                               t.equilibria_reused > 0
                                   ? fmt::format(" and {} taken from an earlier strength draw",
                                                 t.equilibria_reused)
                                   : std::string())
                 : std::string(),
        t.ranks > 1 ? fmt::format(", each holding at most {} of the {} particles",
                                  t.particles_held_max, s.particles.size())
                    : std::string());
  }

 private:
  const RunSpec& spec_;
  std::size_t broken_ = 0;
  bool failure_ = false;  // some bond can break
  StaticStats stats_;
};

}  // namespace

std::unique_ptr<Solver> make_solver(const RunSpec& spec) {
  if (spec.is_static) return std::make_unique<StaticSolver>(spec);
  return std::make_unique<ExplicitSolver>(spec);
}

}  // namespace flexdem::bending
