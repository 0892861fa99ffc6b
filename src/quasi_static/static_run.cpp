#include "quasi_static/static_run.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>

#include <fmt/format.h>

#include "analysis/energy.hpp"
#include "core/errors.hpp"
#include "quasi_static/petsc_env.hpp"

namespace flexdem::quasi_static {

StaticStopped::StaticStopped(int k, int n)
    : std::runtime_error(fmt::format("the static solve was asked to stop in increment {} of {}", k, n)),
      increment(k),
      total(n) {}

StaticRun::StaticRun(const Model& m, State& s, const StaticOptions& opt)
    : m_(m), s_(s), opt_(opt), wall0_(std::chrono::steady_clock::now()) {
  petsc_init(opt.petsc_options);
  const Particles& p = s.particles;
  const std::size_t n = p.size();
  stats_.ranks = mpi_size();
  stats_.linear_solver = resolve_method(opt.linear_solver, n, opt.direct_max_particles);
  double rmax = 0, rmean = 0;
  for (double r : p.radius) rmax = std::max(rmax, r), rmean += r / static_cast<double>(n);
  std::vector<double> px(p.x.begin(), p.x.end());
  layout_ = slab_layout(px);
  // A distributed run (more than one process, an iterative method; the factor's support update
  // reads its columns at any contact, so it keeps every particle on every rank): each rank goes
  // on with its slab of the beam alone, `s` keeps only the bodies, step, time and energies.
  // Ghosts reach 2 r_max + margin + slack beyond the owned particles, slack = 2 r_max: the
  // candidates of an owned particle are all held while no particle has moved more than r_max
  // along x (checked at every increment).
  slack_m_ = 2.0 * rmax;
  if (stats_.ranks > 1 && stats_.linear_solver != "cholesky") {
    slab_.emplace(make_slab(s, layout_, 2.0 * rmax + opt.contact_margin_m + slack_m_));
    layout_ = Layout{};
    std::vector<double>().swap(px);
    s = without_particles(s);
  }
  const Particles& wp = working().particles;
  stats_.particles_held_max = static_cast<std::size_t>(mpi_max(static_cast<double>(wp.size())));
  const std::vector<double> wx(wp.x.begin(), wp.x.end()), wy(wp.y.begin(), wp.y.end()),
      wz(wp.z.begin(), wp.z.end());
  inverse_ = make_tangent_inverse(stats_.linear_solver, layout(), wx, wy, wz, opt.linear_rtol, rmean);
}

StaticRun::~StaticRun() = default;

bool StaticRun::writes() const { return mpi_rank() == 0; }

double StaticRun::reduce_sum(double v) const { return mpi_sum(v); }

double StaticRun::net_load(const std::vector<double>& q, int c) const {
  Evaluation ev;
  sys_->evaluate(q, false, ev, layout().owned);
  double f = 0;
  for (std::size_t a = 0; a < layout().particles(); ++a)
    if (layout().owned[a]) f += ev.load[6 * a + static_cast<std::size_t>(c)];
  return mpi_sum(f);
}

void StaticRun::sync() {  // what `s` keeps of the slab's state
  if (!slab_) return;
  const State& w = slab_->state;
  s_.bodies = w.bodies;
  s_.step = w.step;
  s_.time_s = w.time_s;
  s_.energy = w.energy;
}

StaticStats StaticRun::run(StaticProtocol& protocol) {
  State& w = working();
  const std::size_t nw = w.particles.size();
  NewtonOptions no;
  no.tolerance = opt_.tolerance;
  no.max_iterations = opt_.max_iterations;
  no.remove_drift = opt_.remove_drift;
  no.linear_rtol = opt_.linear_rtol;
  no.max_approach_m = opt_.max_approach_m;
  no.stop_requested = opt_.stop_requested;
  SystemOptions so;
  so.contact_margin_m = opt_.contact_margin_m;
  auto reference = [&](const Evaluation& ev) { return protocol.reference_N(ev, *this); };
  const int total = protocol.increments();
  std::vector<double> q(6 * nw, 0.0), q_prev(6 * nw, 0.0);
  const bool debug = std::getenv("FLEXDEM_NEWTON_DEBUG") != nullptr;
  for (int k = 0; k <= total; ++k) {
    protocol.move(k, *this);
    sync();
    // Predictor: the last increment's displacements scaled to this step.
    std::fill(q.begin(), q.end(), 0.0);
    if (k > 1) {
      const double ratio = protocol.predictor_ratio(k);
      for (std::size_t c = 0; c < q.size(); ++c) q[c] = ratio * q_prev[c];
    }
    const auto T0 = std::chrono::steady_clock::now();
    if (slab_) {
      const double drift = max_drift_m(*slab_);
      if (drift > 0.5 * slack_m_)
        throw NumericalError(fmt::format(
            "increment {} of {}: a particle has moved {:.3g} um along x since the slabs were "
            "made, more than the ghosts' slack of {:.3g} um allows (quasi_static/slab.hpp); run "
            "on one process",
            k, total, drift * 1e6, 0.5 * slack_m_ * 1e6));
    }
    sys_.emplace(m_, w, so);
    const System& sys = *sys_;
    const auto T1 = std::chrono::steady_clock::now();
    protocol.start(k, *this, q);
    const auto T2 = std::chrono::steady_clock::now();
    if (k == 0) {
      // Before the supports carry force: the stiffness one pair of mean stiffness has (a
      // protocol's force scale).
      Evaluation ev;
      sys.evaluate(q, true, ev, layout().owned);
      stiffness_ = mean_pair_stiffness(ev.pairs);
    }
    NewtonResult nr;
    try {
      if (protocol.solved(k)) nr = equilibrate(w, sys, layout(), *inverse_, no, reference, q);
    } catch (const NumericalError& e) {
      throw NumericalError(fmt::format("increment {} of {} ({}): {}", k, total, protocol.where(k), e.what()));
    } catch (const Stopped&) {
      throw StaticStopped(k, total);
    }
    const auto T3 = std::chrono::steady_clock::now();
    if (slab_) {
      sys.commit(q, w, layout().owned);
      for (BodyState& b : w.bodies) {  // the owned particles' reactions, added over the ranks
        b.force = Vec3{mpi_sum(b.force.x), mpi_sum(b.force.y), mpi_sum(b.force.z)};
        b.torque = Vec3{mpi_sum(b.torque.x), mpi_sum(b.torque.y), mpi_sum(b.torque.z)};
      }
      // Each candidate counted by the rank of its first end.
      double owned_candidates = 0;
      for (std::size_t c = 0; c < w.contacts.size(); ++c) owned_candidates += layout().owned[w.contacts.i[c]];
      stats_.contact_candidates = static_cast<std::size_t>(mpi_sum(owned_candidates));
    } else {
      sys.commit(q, w);
      stats_.contact_candidates = w.contacts.size();
    }
    const auto T4 = std::chrono::steady_clock::now();
    q_prev = q;
    stats_.increments = k + 1;
    stats_.newton_iterations += nr.iterations;
    stats_.linear_iterations += nr.linear_iterations;
    stats_.factorizations += nr.factorizations;
    stats_.residual_rel = std::max(stats_.residual_rel, nr.residual_rel);
    stats_.assembly_s += nr.seconds_assembly;
    stats_.linear_s += nr.seconds_linear;
    stats_.evaluation_s += nr.seconds_evaluation;
    w.step = k;
    w.time_s = protocol.time_s(k);
    const auto T5 = std::chrono::steady_clock::now();
    if (slab_) {
      update_energy(m_, w, layout().owned);
      w.energy.bond_elastic = mpi_sum(w.energy.bond_elastic);
      w.energy.contact_elastic = mpi_sum(w.energy.contact_elastic);
      w.energy.kinetic_translational = mpi_sum(w.energy.kinetic_translational);
      w.energy.kinetic_rotational = mpi_sum(w.energy.kinetic_rotational);
    } else {
      update_energy(m_, w);
    }
    sync();
    const auto T6 = std::chrono::steady_clock::now();
    if (debug) {  // where an increment's time goes (FLEXDEM_NEWTON_DEBUG)
      auto D = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
      fmt::print(stderr,
                 "increment {}: {:.3f} s: system {:.3f}, start {:.3f}, solve {:.3f} (evaluation "
                 "{:.3f}, assembly {:.3f}, linear {:.3f}), commit {:.3f}, energies {:.3f}\n",
                 k, D(T0, T6), D(T0, T1), D(T1, T2), D(T2, T3), nr.seconds_evaluation,
                 nr.seconds_assembly, nr.seconds_linear, D(T3, T4), D(T5, T6));
    }
    if (k == total) break;  // recorded below, with the whole state
    // (Rank 0 decides: only it records, so only its snapshots are current.)
    const bool whole = slab_ && mpi_max(writes() && protocol.wants_state(k) ? 1.0 : 0.0) > 0;
    if (whole) s_ = gather_whole(*slab_);
    protocol.record(k, *this);
    if (whole) s_ = without_particles(s_);  // back to the bodies, step, time and energies
  }
  // The last increment: the solver's memory freed first, so that rank 0's whole state does not
  // come on top of it.
  sys_.reset();
  inverse_.reset();
  if (slab_) {
    s_ = gather_whole(*slab_);
    slab_.reset();
  }
  protocol.record(total, *this);
  stats_.solve_wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
  return stats_;
}

}  // namespace flexdem::quasi_static
