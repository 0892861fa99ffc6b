#include "quasi_static/static_run.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>

#include <fmt/format.h>

#include "analysis/energy.hpp"
#include "core/errors.hpp"
#include "quasi_static/petsc_env.hpp"

namespace flexdem::quasi_static {

StaticStopped::StaticStopped(int k, int n, bool cp)
    : std::runtime_error(fmt::format("the static solve was asked to stop in increment {} of {}", k, n)),
      increment(k),
      total(n),
      checkpointed(cp) {}

void save(io::CheckpointWriter& w, const BreakingProgress& p) {
  const StaticStats& t = p.stats;
  w.put_scalar("static.increment", static_cast<std::int64_t>(p.increment));
  w.put_scalar("static.level", p.level);
  w.put_scalar("static.highest_level", p.highest_level);
  w.put_scalar("static.after_break", static_cast<std::int64_t>(p.after_break));
  w.put_scalar("static.broken", static_cast<std::int64_t>(p.broken));
  w.put("static.counts", std::vector<std::int64_t>{t.increments, t.newton_iterations,
                                                   t.linear_iterations, t.factorizations,
                                                   t.equilibria, t.break_events});
  w.put("static.reals", std::vector<double>{t.residual_rel, t.assembly_s, t.linear_s,
                                            t.evaluation_s, t.break_ratio_error});
}

BreakingProgress load_breaking_progress(const io::CheckpointReader& r) {
  BreakingProgress p;
  p.increment = static_cast<int>(r.scalar_i64("static.increment"));
  p.level = r.scalar_f64("static.level");
  p.highest_level = r.scalar_f64("static.highest_level");
  p.after_break = r.scalar_i64("static.after_break") != 0;
  p.broken = static_cast<std::size_t>(r.scalar_i64("static.broken"));
  std::vector<std::int64_t> c;
  std::vector<double> x;
  r.get("static.counts", c);
  r.get("static.reals", x);
  if (c.size() != 6 || x.size() != 5)
    throw io::CheckpointError(r.name() + ": the sections 'static.counts' and 'static.reals' are malformed");
  StaticStats& t = p.stats;
  t.increments = static_cast<int>(c[0]), t.newton_iterations = static_cast<int>(c[1]);
  t.linear_iterations = static_cast<int>(c[2]), t.factorizations = static_cast<int>(c[3]);
  t.equilibria = static_cast<int>(c[4]), t.break_events = static_cast<int>(c[5]);
  t.residual_rel = x[0], t.assembly_s = x[1], t.linear_s = x[2], t.evaluation_s = x[3];
  t.break_ratio_error = x[4];
  return p;
}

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
  x0_.assign(wp.x.begin(), wp.x.end()), y0_.assign(wp.y.begin(), wp.y.end());
  z0_.assign(wp.z.begin(), wp.z.end());
  r_mean_ = rmean;
  new_inverse();
}

void StaticRun::new_inverse() {
  inverse_ = make_tangent_inverse(stats_.linear_solver, layout(), x0_, y0_, z0_, opt_.linear_rtol, r_mean_);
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

const char* to_string(StaticPoint::Kind k) {
  switch (k) {
    case StaticPoint::at_increment: return "increment";
    case StaticPoint::at_break: return "break";
    case StaticPoint::after_break: return "after_break";
  }
  return "?";
}
const char* to_string(StaticPoint::Branch b) { return b == StaticPoint::loading ? "loading" : "snap_back"; }

NewtonResult StaticRun::solve_at(StaticProtocol& protocol, int k, double from, double to,
                                 std::vector<double>& q, bool solve) {
  State& w = working();
  // On the elastic path (elastic_path.hpp): the committed state's hash before the supports move.
  const bool elastic = on_elastic_path_;
  on_elastic_path_ = false;
  ElasticPath* path = elastic && solve ? opt_.elastic_path.get() : nullptr;
  // Leaving the elastic path, the linear solver starts afresh (a new factor or multigrid set-up):
  // its state then does not depend on whether the solves before were solved here or taken from
  // an ElasticPath, and a strength draw ends in the bits it ends in run alone.
  if (breaking_ && solve && !elastic && !left_elastic_path_) {
    new_inverse();
    left_elastic_path_ = true;
  }
  const std::uint64_t from_state = path ? state_hash(w) : 0;
  protocol.move(to, *this);
  sync();
  const int total = protocol.increments();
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
  sys_.emplace(m_, w, so_);
  const System& sys = *sys_;
  const auto T1 = std::chrono::steady_clock::now();
  protocol.start(k, from, to, *this, q);
  const auto T2 = std::chrono::steady_clock::now();
  if (stats_.increments == 0 && stiffness_.pairs == 0) {
    // Before the supports carry force: the stiffness one pair of mean stiffness has (a
    // protocol's force scale).
    Evaluation ev;
    sys.evaluate(q, true, ev, layout().owned);
    stiffness_ = mean_pair_stiffness(ev.pairs);
  }
  if (path) {
    if (const ElasticPath::Step* kept = path->find(from_state, k, from, to)) {
      q = kept->q;
      ++stats_.equilibria_reused;
      return kept->result;
    }
  }
  auto reference = [&](const Evaluation& ev) { return protocol.reference_N(ev, *this); };
  NewtonResult nr;
  try {
    if (solve) nr = equilibrate(w, sys, layout(), *inverse_, no_, reference, q);
  } catch (const NumericalError& e) {
    throw NumericalError(fmt::format("increment {} of {} ({}): {}", k, total, protocol.where(to), e.what()));
  } catch (const Stopped&) {
    throw StaticStopped(k, total);
  }
  if (path) path->add(ElasticPath::Step{from_state, k, from, to, q, nr});
  // Every solve counts, also the trial levels of a break's search that are not committed.
  if (solve) ++stats_.equilibria;
  stats_.newton_iterations += nr.iterations;
  stats_.linear_iterations += nr.linear_iterations;
  stats_.factorizations += nr.factorizations;
  stats_.assembly_s += nr.seconds_assembly;
  stats_.linear_s += nr.seconds_linear;
  stats_.evaluation_s += nr.seconds_evaluation;
  const auto T3 = std::chrono::steady_clock::now();
  if (debug_) {  // where an increment's time goes (FLEXDEM_NEWTON_DEBUG)
    auto D = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
    fmt::print(stderr,
               "increment {} ({}): system {:.3f} s, start {:.3f}, solve {:.3f} (evaluation {:.3f}, "
               "assembly {:.3f}, linear {:.3f}), {} Newton iterations\n",
               k, protocol.where(to), D(T0, T1), D(T1, T2), D(T2, T3), nr.seconds_evaluation,
               nr.seconds_assembly, nr.seconds_linear, nr.iterations);
  }
  return nr;
}

void StaticRun::commit_at(StaticProtocol& protocol, int k, double level,
                          const std::vector<double>& q, const NewtonResult& nr) {
  State& w = working();
  const System& sys = *sys_;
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
  stats_.increments = std::max(stats_.increments, k + 1);
  stats_.residual_rel = std::max(stats_.residual_rel, nr.residual_rel);
  w.step = k;
  w.time_s = protocol.time_s(level);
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
}

void StaticRun::record_at(StaticProtocol& protocol, const StaticPoint& point) {
  // (Rank 0 decides: only it records, so only its snapshots are current.)
  const bool whole = slab_ && mpi_max(writes() && protocol.wants_state(point.level) ? 1.0 : 0.0) > 0;
  if (whole) s_ = gather_whole(*slab_);
  protocol.record(point, *this);
  if (whole) s_ = without_particles(s_);  // back to the bodies, step, time and energies
}

void StaticRun::finish(StaticProtocol& protocol, const StaticPoint& point, bool record) {
  // The last record: the solver's memory freed first, so that rank 0's whole state does not come
  // on top of it.
  sys_.reset();
  inverse_.reset();
  if (slab_) {
    s_ = gather_whole(*slab_);
    slab_.reset();
  }
  if (record) protocol.record(point, *this);
  stats_.solve_wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
}

void StaticRun::set_up_solve() {
  no_ = NewtonOptions{};
  no_.tolerance = opt_.tolerance;
  no_.max_iterations = opt_.max_iterations;
  no_.remove_drift = opt_.remove_drift;
  no_.linear_rtol = opt_.linear_rtol;
  no_.max_approach_m = opt_.max_approach_m;
  no_.stop_requested = opt_.stop_requested;
  so_ = SystemOptions{};
  so_.contact_margin_m = opt_.contact_margin_m;
  debug_ = std::getenv("FLEXDEM_NEWTON_DEBUG") != nullptr;
}

void StaticRun::with_whole(const std::function<void()>& f) {
  if (slab_) s_ = gather_whole(*slab_);
  f();
  if (slab_) s_ = without_particles(s_);
}

StaticStats StaticRun::run(StaticProtocol& protocol, const BreakingProgress* resume) {
  set_up_solve();
  if (protocol.breaks_bonds()) return run_breaking(protocol, resume);
  if (resume) throw std::logic_error("StaticRun::run: only a run with bond failure resumes");
  const std::size_t nw = working().particles.size();
  const int total = protocol.increments();
  std::vector<double> q(6 * nw, 0.0), q_prev(6 * nw, 0.0);
  for (int k = 0; k <= total; ++k) {
    // Predictor: the last increment's displacements scaled to this step.
    std::fill(q.begin(), q.end(), 0.0);
    if (k > 1) {
      const double ratio = protocol.predictor_ratio(k);
      for (std::size_t c = 0; c < q.size(); ++c) q[c] = ratio * q_prev[c];
    }
    const double from = protocol.level(std::max(k - 1, 0)), to = protocol.level(k);
    const NewtonResult nr = solve_at(protocol, k, from, to, q, protocol.solved(k));
    commit_at(protocol, k, to, q, nr);
    q_prev = q;
    StaticPoint pt;
    pt.increment = k, pt.level = to, pt.equilibria = stats_.equilibria;
    if (k == total) {
      finish(protocol, pt);
      break;
    }
    record_at(protocol, pt);
  }
  return stats_;
}

StaticRun::Trial StaticRun::trial_at(StaticProtocol& protocol, int k, double from, double level,
                                     std::vector<double> q) {
  Trial t;
  t.level = level;
  t.nr = solve_at(protocol, k, from, level, q, true);
  t.q = std::move(q);
  sys_->bond_ratios(t.q, layout().owned, t.ratios);
  t.max_ratio = max_ratio(t.ratios);
  return t;
}

StaticRun::Trial StaticRun::find_break(StaticProtocol& protocol, int k, double from, Trial lo,
                                       Trial hi) {
  // Regula falsi on the largest ratio, each bond's ratio interpolated between the bracket's
  // ends (break_events.hpp), with the Illinois step against a stalled end; every trial is an
  // equilibrium from the committed state, its predictor interpolated between the ends.
  const double tol = opt_.break_tolerance;
  int stalled_lo = 0, stalled_hi = 0;
  for (int it = 0; it < opt_.max_break_solves; ++it) {
    double level = crossing_level(lo.level, lo.ratios, hi.level, hi.ratios);
    // Illinois: after two steps on the same side, aim at the midpoint of the other's share.
    if (stalled_lo >= 2 || stalled_hi >= 2) level = 0.5 * (lo.level + hi.level);
    const double span = hi.level - lo.level;
    if (!(std::fabs(level - lo.level) > 1e-15 * std::fabs(span)) ||
        !(std::fabs(hi.level - level) > 1e-15 * std::fabs(span)))
      return hi;  // the bracket is as narrow as the levels' rounding: hi is at the break
    const double f = (level - lo.level) / span;
    std::vector<double> q(lo.q.size());
    for (std::size_t c = 0; c < q.size(); ++c) q[c] = lo.q[c] + f * (hi.q[c] - lo.q[c]);
    Trial t = trial_at(protocol, k, from, level, std::move(q));
    if (std::fabs(t.max_ratio - 1.0) <= tol) return t;
    if (t.max_ratio < 1.0) {
      lo = std::move(t);
      ++stalled_lo, stalled_hi = 0;
    } else {
      hi = std::move(t);
      ++stalled_hi, stalled_lo = 0;
    }
  }
  throw NumericalError(fmt::format(
      "increment {}: the level of the next bond break was not found within {} solves (largest "
      "failure ratio {:.9g} at {}, {:.9g} at {}); raise test.max_break_solves or "
      "test.break_tolerance",
      k, opt_.max_break_solves, lo.max_ratio, protocol.where(lo.level), hi.max_ratio,
      protocol.where(hi.level)));
}

void StaticRun::system_at(StaticProtocol& protocol, double level) {
  protocol.move(level, *this);
  sync();
  sys_.emplace(m_, working(), so_);
}

void StaticRun::commit_with_work(StaticProtocol& protocol, int k, double level,
                                 const std::vector<double>& q, const NewtonResult& nr) {
  // The work of the supports on the beam, by the trapezoid rule between committed equilibria
  // (a static solve has no path between them): W += 1/2 (F_before + F_after) . (x_after -
  // x_before), F the supports' force on the beam (minus the particles' force on them).
  State& w = working();
  commit_at(protocol, k, level, q, nr);
  double work = 0;
  for (std::size_t b = 0; b < w.bodies.size(); ++b) {
    const Vec3 f = (bodies_c_[b].force + w.bodies[b].force) * -0.5;
    const Vec3 dx = w.bodies[b].position - bodies_c_[b].position;
    work += f.x * dx.x + f.y * dx.y + f.z * dx.z;
  }
  w.energy.body_work += work;
  bodies_c_ = w.bodies;
  sync();
}

std::vector<Vec3> StaticRun::body_forces_at(double level) {
  if (!probe_) throw std::logic_error("StaticRun::body_forces_at: only during a run with bond failure");
  return probe_(level);
}

void StaticRun::mark_debris() {
  const State& w = working();
  const std::size_t n = w.particles.size();
  const std::vector<std::uint8_t> held = held_by_bonds(w);
  double held_owned = 0;
  for (std::size_t a = 0; a < n; ++a) held_owned += owned(a) && held[a] ? 1 : 0;
  // A beam without bonds (a packing of contacts) has no debris.
  std::vector<double> mine;  // the whole state's storage indices of this rank's debris
  if (reduce_sum(held_owned) > 0)
    for (std::size_t a = 0; a < n; ++a)
      if (owned(a) && !held[a]) mine.push_back(static_cast<double>(slab_ ? slab_->whole[a] : a));
  std::vector<double> all = slab_ ? mpi_allgather(mine) : mine;
  so_.debris.clear();
  if (all.empty()) return;
  std::sort(all.begin(), all.end());
  so_.debris.assign(n, 0);
  for (std::size_t a = 0; a < n; ++a) {
    const double whole = static_cast<double>(slab_ ? slab_->whole[a] : a);
    so_.debris[a] = std::binary_search(all.begin(), all.end(), whole) ? 1 : 0;
  }
}

StaticStats StaticRun::run_breaking(StaticProtocol& protocol, const BreakingProgress* resume) {
  breaking_ = true;
  left_elastic_path_ = resume && resume->stats.break_events > 0;
  State& w = working();
  const std::size_t nq = 6 * w.particles.size();
  const int total = protocol.increments();
  const double tol = opt_.break_tolerance;
  const double l0 = protocol.level(0);
  double lc = l0;               // the committed level
  double l_max = lc;            // the highest level reached (the branch)
  // The predictors: the last committed step up the levels and the last one down, with their
  // changes of level. A step is predicted by the last one in its direction, scaled (exact for a
  // linear network at any scale); a step down with none before it by the last step up.
  std::vector<double> dq_up, dq_down;
  double dl_up = 0, dl_down = 0;
  double arrested = 0;          // the largest ratio where a crack arrested (0: none pending)
  int k = 1;                    // the increment the loading is in
  bool after_break = false;     // the committed state follows a break event
  if (resume) {
    // From a safe point: the committed state is `s`; the predictor starts from zero.
    const std::string method = stats_.linear_solver;
    const int ranks = stats_.ranks;
    const std::size_t held = stats_.particles_held_max;
    stats_ = resume->stats;
    stats_.linear_solver = method, stats_.ranks = ranks, stats_.particles_held_max = held;
    k = resume->increment, lc = resume->level, l_max = resume->highest_level;
    after_break = resume->after_break;
    broken_ = resume->broken;
    mark_debris();
    system_at(protocol, lc);
    Evaluation ev;  // the protocol's force scale, as increment 0 measured it
    sys_->evaluate(std::vector<double>(nq, 0.0), true, ev, layout().owned);
    stiffness_ = mean_pair_stiffness(ev.pairs);
    bodies_c_ = w.bodies;
  } else {
    // Increment 0: the specimen as given.
    mark_debris();
    std::vector<double> q(nq, 0.0);
    on_elastic_path_ = true;
    const NewtonResult nr = solve_at(protocol, 0, lc, lc, q, protocol.solved(0));
    commit_at(protocol, 0, lc, q, nr);
    bodies_c_ = w.bodies;
  }
  auto point = [&](int kk, double level, StaticPoint::Kind kind) {
    StaticPoint p;
    p.increment = kk, p.level = level, p.kind = kind;
    p.events = stats_.break_events;
    p.broken = broken_;
    p.branch = level < l_max - 1e-12 * std::fabs(l_max) ? StaticPoint::snap_back : StaticPoint::loading;
    p.equilibria = stats_.equilibria;
    l_max = std::max(l_max, level);
    p.highest_level = l_max;
    return p;
  };
  // The predictor for a solve from the committed level to `level` (dq_up, dq_down above).
  auto predictor = [&](double level) {
    std::vector<double> q(nq, 0.0);
    const bool down = level < lc && dl_down != 0;
    const std::vector<double>& dq = down ? dq_down : dq_up;
    const double dl = down ? dl_down : dl_up;
    if (dl != 0)
      for (std::size_t c = 0; c < nq; ++c) q[c] = dq[c] * ((level - lc) / dl);
    return q;
  };
  // body_forces_at: from the committed state in one solve, predicted by the last step up; where
  // Newton does not reach that far (a reload from deep in a snap-back), through the increments'
  // levels between, each solve's displacements scaled to predict the next. The supports and the
  // System are back at the committed level after.
  probe_ = [&](double level) {
    Trial t;
    try {
      t = trial_at(protocol, k, lc, level, predictor(level));
    } catch (const NumericalError&) {
      std::vector<double> q = predictor(level);
      double at = lc;
      bool first = true;
      for (int kk = 1; kk <= total + 1; ++kk) {
        const double to = kk <= total ? std::min(protocol.level(kk), level) : level;
        if (to <= at + 1e-12 * std::fabs(level)) continue;
        std::vector<double> p = first ? predictor(to) : q;
        if (!first)
          for (double& v : p) v *= (to - lc) / (at - lc);
        t = trial_at(protocol, k, lc, to, std::move(p));
        q = t.q, at = to, first = false;
        if (to >= level) break;
      }
    }
    std::vector<Vec3> f = t.nr.last.body_force;  // (summed over the ranks by Newton)
    system_at(protocol, lc);
    return f;
  };
  struct ProbeEnd {
    StaticRun& r;
    ~ProbeEnd() { r.probe_ = nullptr; }
  } probe_end{*this};
  // The committed state's own ratios.
  auto committed_trial = [&]() {
    Trial t;
    t.level = lc;
    t.q.assign(nq, 0.0);
    system_at(protocol, lc);
    sys_->bond_ratios(t.q, layout().owned, t.ratios);
    t.max_ratio = max_ratio(t.ratios);
    return t;
  };
  // A safe point: the committed state and these few numbers are all the run needs to go on.
  auto safe_point = [&]() {
    BreakingProgress p;
    p.increment = k, p.level = lc, p.highest_level = l_max, p.after_break = after_break;
    p.stats = stats_, p.broken = broken_;
    if (protocol.safe_point(p, *this)) throw StaticStopped(k, total, true);
  };
  bool done = false;
  // One break event at ev (committed already when `committed`): its equilibrium committed and
  // recorded, its bonds broken, the beam solved again at the same level and recorded. Returns
  // whether the test is over.
  auto event = [&](Trial& ev, bool committed) {
    if (!committed) {
      // A snap-back step of the damaged beam predicts the next one down better than a loading
      // step of the beam before its last breaks; a step up after a deep snap-back is predicted
      // by the last step up (a small step down scaled to it would fling whatever moved in it,
      // a grain popping out, far out of place).
      if (ev.level > lc) dq_up = ev.q, dl_up = ev.level - lc;
      if (ev.level < lc) dq_down = ev.q, dl_down = ev.level - lc;
      system_at(protocol, ev.level);  // (the search's last System may be another level's)
      commit_with_work(protocol, k, ev.level, ev.q, ev.nr);
      lc = ev.level;
    }
    stats_.break_ratio_error = std::max(stats_.break_ratio_error, std::fabs(ev.max_ratio - 1.0));
    ++stats_.break_events;
    StaticPoint pb = point(k, lc, StaticPoint::at_break);
    record_at(protocol, pb);
    if (protocol.finished(pb, *this)) return true;  // (a snap-back below the stop level)
    // Every bond at ratio >= 1 - tol breaks (at least the most critical).
    Trial c = committed_trial();
    const BreakPlace at{k, protocol.time_s(lc), stats_.break_events, lc, protocol.force_N(*this)};
    const double fracture0 = w.energy.fracture;
    const std::vector<StaticBreak> br =
        break_bonds_at(w, *sys_, c.ratios, std::min(1.0 - tol, c.max_ratio), at);
    broken_ += br.size();
    sync();
    mark_debris();
    protocol.broke(br, *this);
    // Solved again at the same level without them. The elastic energy the beam releases beyond
    // the broken springs' own is what a dynamic run would carry away as a stress wave: booked
    // as dissipated, so that the balance closes at every equilibrium.
    const double elastic0 = w.energy.bond_elastic + w.energy.contact_elastic;
    Trial a = trial_at(protocol, k, lc, lc, std::vector<double>(nq, 0.0));
    commit_with_work(protocol, k, lc, a.q, a.nr);
    const double released = elastic0 - (w.energy.bond_elastic + w.energy.contact_elastic);
    w.energy.dissipated += released - (w.energy.fracture - fracture0);
    sync();
    const StaticPoint pa = point(k, lc, StaticPoint::after_break);
    record_at(protocol, pa);
    after_break = true;
    return protocol.finished(pa, *this);
  };
  StaticPoint last;
  if (!resume) {
    last = point(0, lc, StaticPoint::at_increment);
    record_at(protocol, last);
    done = protocol.finished(last, *this);
  }
  while (!done) {
    if (after_break) {
      // The bonds after a break event: arrested, the next ones at their strength here, or past
      // it (the snap-back: lower the level until the most critical is at ratio 1).
      Trial up = committed_trial();
      if (up.max_ratio < 1.0 - tol) {  // arrested: loading resumes above the committed level
        after_break = false;
        arrested = up.max_ratio;
        // Loading resumes at the increment it broke in, or, after a snap-back deeper than two
        // increments (a grain stripped out of the crack's flank takes the level down to a tenth
        // of the peak's), on the increments' grid from the first level above this one: a
        // reload in one step that long is beyond Newton's reach from the scaled predictor.
        int first = 1;
        while (first <= total && protocol.level(first) <= lc + 1e-12 * std::fabs(lc)) ++first;
        if (k - first > 2) k = first;
        while (k <= total && protocol.level(k) <= lc + 1e-12 * std::fabs(lc)) ++k;
        if (k > total) break;
        safe_point();
        continue;
      }
      if (up.max_ratio <= 1.0 + tol) {
        done = event(up, true);
      } else {
        // The first guess scales the level from the test's start by the largest ratio (exact for
        // a linear network loaded from zero), then secants through the largest ratio until it is
        // below 1 + tol, then the bracket's search.
        Trial down;
        double guess = l0 + (lc - l0) / up.max_ratio;
        for (int it = 0;; ++it) {
          if (it >= opt_.max_break_solves)
            throw NumericalError(fmt::format(
                "increment {}: no level below {} found at which the beam holds after break "
                "event {} ({} solves)",
                k, protocol.where(lc), stats_.break_events, it));
          down = trial_at(protocol, k, lc, guess, predictor(guess));
          if (down.max_ratio < 1.0 + tol) break;
          const double slope = (up.max_ratio - down.max_ratio) / (up.level - guess);
          const double floor = l0 + 0.5 * (guess - l0);
          const double next = slope > 0 ? guess - (down.max_ratio - 1.0) / slope : floor;
          up = std::move(down);
          guess = std::max(next, floor);
        }
        Trial ev = std::fabs(down.max_ratio - 1.0) <= tol
                       ? std::move(down)
                       : find_break(protocol, k, lc, std::move(down), std::move(up));
        done = event(ev, false);
      }
      if (!done) safe_point();
      continue;
    }
    if (k > total) break;
    const double to = protocol.level(k);
    // After an arrest the next break is near: scaled from the test's start by the largest ratio
    // (exact for a linear network, as the snap-back's first guess), it is tried before the
    // increment's level, and brackets the search from whichever side it lands on.
    std::optional<Trial> lo_hint;
    if (arrested > 0) {
      const double guess = l0 + (lc - l0) / arrested;
      arrested = 0;
      if (guess > lc && guess < to) {
        Trial g = trial_at(protocol, k, lc, guess, predictor(guess));
        if (g.max_ratio >= 1.0 - tol) {
          Trial ev = g.max_ratio <= 1.0 + tol
                         ? std::move(g)
                         : find_break(protocol, k, lc, committed_trial(), std::move(g));
          done = event(ev, false);
          if (!done) safe_point();
          continue;
        }
        lo_hint = std::move(g);
      }
    }
    // (Before the first break, the solve is the same for every strength draw.)
    on_elastic_path_ = stats_.break_events == 0;
    Trial hi = trial_at(protocol, k, lc, to, predictor(to));
    if (hi.max_ratio < 1.0 - tol) {  // no break in this increment
      dq_up = hi.q, dl_up = to - lc;
      commit_with_work(protocol, k, to, hi.q, hi.nr);
      lc = to;
      last = point(k, to, StaticPoint::at_increment);
      if (k == total) {  // the last record, with the whole state
        finish(protocol, last);
        protocol.finished(last, *this);
        return stats_;
      }
      record_at(protocol, last);
      done = protocol.finished(last, *this);
      ++k;
      if (!done) safe_point();
      continue;
    }
    // A break lies between the committed level (or the guess below it) and this increment's.
    Trial lo = lo_hint ? std::move(*lo_hint) : committed_trial();
    if (lo.max_ratio >= 1.0 - tol) {
      done = event(lo, true);
    } else {
      Trial ev = hi.max_ratio <= 1.0 + tol ? std::move(hi)
                                           : find_break(protocol, k, lc, std::move(lo), std::move(hi));
      done = event(ev, false);
    }
    if (!done) safe_point();
  }
  // The end of a fracture (or of the increments after a break event): recorded already; the
  // whole state gathered for the results.
  finish(protocol, last, false);
  return stats_;
}

}  // namespace flexdem::quasi_static
