#include "step/engine.hpp"

#include <algorithm>
#include <cmath>

#include "core/parallel.hpp"

#include <fmt/format.h>

#include "bodies/body_contacts.hpp"
#include "core/errors.hpp"
#include "integrate/velocity_verlet.hpp"
#include "neighbor/verlet_list.hpp"
#include "step/bond_breaks.hpp"
#include "step/bond_stage.hpp"
#include "step/contact_stage.hpp"
#include "step/gather.hpp"

namespace flexdem {

Engine::Engine(const Model& model, State& state) : model_(model), state_(state) {
  if (state_.bodies.size() != model_.bodies.size())
    throw std::logic_error("State::bodies must match Model::bodies");
  refresh();
}

Engine::Engine(const Model& model, State& state, Resume) : model_(model), state_(state) {
  if (state_.bodies.size() != model_.bodies.size())
    throw std::logic_error("State::bodies must match Model::bodies");
  // Only derived topology: the partner lists follow from the bond list and the restored Verlet
  // list (both ordered by partner id, so they are the ones the interrupted run had).
  derive_bond_topology();
  ws_.contact_partners = build_partners(state_.particles.size(), state_.contacts.i,
                                        state_.contacts.j, state_.particles.id);
  ws_.contact_builds_seen = state_.contacts.builds;
}

void Engine::derive_bond_topology() {
  derive_bond_exclusions();
  ws_.bond_failure = false;
  for_each_bond_table(state_.bonds, ws_.bonds, [&](const auto& b, auto& w) {
    using L = typename std::decay_t<decltype(b)>::Law;
    w.segments = build_bond_segments(state_.particles.size(), b.i, b.j);
    w.cache = L::cache(b);
    // The failure check runs only if some intact bond can break (finite strength).
    w.failure = L::can_fail && L::failure_possible(b);
    w.pending.assign(w.failure ? b.size() : 0, 0);
    w.block_pending.assign(w.failure ? (b.size() + kPairBlock - 1) / kPairBlock : 0, 0);
    ws_.bond_failure = ws_.bond_failure || w.failure;
  });
  ws_.breaks.clear();
}

Partners intact_bond_partners(const State& s) {
  // Intact bonds only, of every law: a broken bond's pair is an ordinary contact candidate
  // (spec §8). Pairs are listed table by table; the partner lists are sorted by partner id, so
  // the order of the tables does not matter.
  const std::size_t n = s.particles.size();
  std::size_t tables_used = 0;
  bool all_intact = true;
  s.bonds.for_each([&](const auto& b) {
    tables_used += b.size() > 0;
    all_intact = all_intact && std::all_of(b.intact.begin(), b.intact.end(),
                                           [](std::uint8_t v) { return v != 0; });
  });
  if (tables_used == 1 && all_intact) {  // the usual case: no copy
    Partners out;
    s.bonds.for_each([&](const auto& b) {
      if (b.size() > 0) out = build_partners(n, b.i, b.j, s.particles.id);
    });
    return out;
  }
  avec<std::uint32_t> i, j;
  s.bonds.for_each([&](const auto& b) {
    for (std::size_t k = 0; k < b.size(); ++k)
      if (b.intact[k]) i.push_back(b.i[k]), j.push_back(b.j[k]);
  });
  return build_partners(n, i, j, s.particles.id);
}

void Engine::derive_bond_exclusions() {
  ws_.bond_partners = intact_bond_partners(state_);
  ws_.outer_contacts.invalidate();  // built with the old exclusions
}

void Engine::refresh() {
  derive_bond_topology();
  // Force a neighbour rebuild (bond exclusions may have changed) and new contact partner lists.
  state_.contacts.builds = 0;
  ws_.contact_builds_seen = -1;
  compute_forces(0.0);
}

void Engine::set_use_contact_radius(bool on) { state_.use_contact_radius = on; }

// The whole time step, stage by stage (ARCHITECTURE.md, "One time step").
void Engine::step() {
  const Model& m = model_;
  State& s = state_;
  double t0 = timing_ ? parallel::wall_time_s() : 0.0;
  // 1. integrate: first half-kick and drift, x(t+dt), v(t+dt/2)
  const DriftReport drift = integrate_first_half(m, s);
  if (drift.max_frac > m.max_step_displacement_frac) {
    const auto a = drift.particle;
    throw NumericalError(fmt::format(
        "step {}: particle {} moved {:.3g} of its radius in one step (limit {:.3g}); likely cause: "
        "time step too large for the stiffness, or overlapping input",
        s.step + 1, s.particles.id[a], drift.max_frac, m.max_step_displacement_frac));
  }
  // 2. bodies: prescribed motion of supports
  move_bodies(m, s);
  if (timing_) times_.integrate += parallel::wall_time_s() - t0;
  // 3-7. neighbours, contacts, bonds, gather, supports, damping (the neighbour check takes the
  // displacement the drift measured)
  ref_d2_max_ = drift.ref_d2_max;
  compute_forces(m.dt_s);
  // 8. integrate: second half-kick, v(t+dt) (and FIRE's power sums, when asked for)
  if (timing_) t0 = parallel::wall_time_s();
  const bool finite = integrate_second_half(m, s, power_on_ ? &power_ : nullptr);
  s.step += 1;
  s.time_s += m.dt_s;
  // 9. guard: NaN/Inf stops the run naming particle, step and quantity
  if (!finite) check_finite();
  if (timing_) times_.integrate += parallel::wall_time_s() - t0;
  // 10. failure: bonds found past their strength in stage 5 break now, in bond-id order; their
  // pairs leave the Verlet exclusions and the list is rebuilt at once, so the state at the end of
  // the step (and a checkpoint of it) is complete (step/bond_breaks.hpp)
  if (ws_.bond_failure) {
    if (timing_) t0 = parallel::wall_time_s();
    const std::size_t broken = break_bonds(m, s, ws_);
    if (broken > 0) {
      derive_bond_exclusions();
      verlet_rebuild(s.particles, ws_.bond_partners, m.neighbor_skin_m, s.use_contact_radius,
                     s.contacts);
    }
    if (timing_) times_.bonds += parallel::wall_time_s() - t0;
    // The forces of x(t+dt) again, without the broken bonds (history is not advanced), so the
    // next half-kick does not apply a load that no longer exists: the run continues as velocity
    // Verlet of the new system, and the energy balance closes (half a kick of the broken bonds'
    // force would not). compute_forces times its own stages.
    if (broken > 0) {
      compute_forces(0.0);
      if (power_on_) power_ = flexdem::power_sums(s.particles);  // of the new forces
    }
  }
}

void Engine::compute_forces(double dt_hist) {
  const Model& m = model_;
  State& s = state_;
  auto lap = [this, t = timing_ ? parallel::wall_time_s() : 0.0](double StageTimes::*field) mutable {
    if (!timing_) return;
    const double now = parallel::wall_time_s();
    times_.*field += now - t;
    t = now;
  };
  // 3. neighbours: rebuild only when the largest displacement exceeds skin/2
  const double worst_d2 = ref_d2_max_;
  ref_d2_max_ = -1;  // measured for this evaluation only
  if (verlet_needs_rebuild(s.particles, s.contacts, m.neighbor_skin_m, s.use_contact_radius,
                           worst_d2)) {
    verlet_rebuild(s.particles, ws_.bond_partners, m.neighbor_skin_m, s.use_contact_radius,
                   s.contacts, ws_.outer_contacts);
  }
  if (ws_.contact_builds_seen != s.contacts.builds) {
    ws_.contact_partners =
        build_partners(s.particles.size(), s.contacts.i, s.contacts.j, s.particles.id);
    ws_.contact_builds_seen = s.contacts.builds;
  }
  lap(&StageTimes::neighbors);
  // 4. contacts: Hertz–Mindlin per candidate pair into per-pair-end slots
  const double diss_contacts = contact_forces(m, s, ws_, dt_hist);
  lap(&StageTimes::contacts);
  // 5. bonds: each table's law per bond, into the table's per-segment records (and failure
  // flags), tables in registration order
  for_each_bond_table(s.bonds, ws_.bonds, [&](auto& b, auto& w) {
    using L = typename std::decay_t<decltype(b)>::Law;
    if (b.size() == 0) return;
    bond_stage(s.particles, b, w.segments, L::context(m, w.cache), dt_hist, w.failure,
               {&w.pending, &w.block_pending});
  });
  lap(&StageTimes::bonds);
  // 6. gather: per-particle sums ordered by partner id (deterministic)
  gather_pair_loads(s.particles, ws_);
  lap(&StageTimes::gather);
  // 7. supports: particle–body contacts add forces; body reactions recorded
  const BodyStepEnergy be = body_contacts(m, s);
  // 7b. optional viscous damping and prescribed-particle reactions
  const DampingEnergy de = apply_damping_and_constraints(m, s);
  lap(&StageTimes::supports);
  if (dt_hist > 0) {
    s.energy.dissipated += diss_contacts + be.dissipated + de.dissipated;
    s.energy.body_work += be.work + de.constraint_work;
  }
}

void Engine::run(std::int64_t n, const std::function<void(const State&)>& after_step) {
  for (std::int64_t k = 0; k < n; ++k) {
    step();
    if (after_step) after_step(state_);
  }
}

void Engine::check_finite() const {
  const Particles& p = state_.particles;
  const std::size_t n = p.size();
  // Called only when the step's cheap check failed: find the first offending particle and
  // quantity in storage order.
  struct Q {
    const char* name;
    const avec<double>* v;
  };
  // Causes before effects: a bad force makes a bad velocity, which makes a bad position.
  const Q qs[] = {{"force x", &p.fx},           {"force y", &p.fy},
                  {"force z", &p.fz},           {"torque x", &p.tx},
                  {"torque y", &p.ty},          {"torque z", &p.tz},
                  {"velocity x", &p.vx},        {"velocity y", &p.vy},
                  {"velocity z", &p.vz},        {"angular velocity x", &p.wx},
                  {"angular velocity y", &p.wy}, {"angular velocity z", &p.wz},
                  {"position x", &p.x},         {"position y", &p.y},
                  {"position z", &p.z}};
  for (std::size_t a = 0; a < n; ++a)
    for (const Q& q : qs)
      if (!std::isfinite((*q.v)[a]))
        throw NumericalError(fmt::format(
            "step {}: {} of particle {} is {} (likely cause: time step too large for the "
            "stiffness, or overlapping input)",
            state_.step, q.name, p.id[a], (*q.v)[a]));
  // Finite values can still overflow when summed; nothing is wrong then.
}

}  // namespace flexdem
