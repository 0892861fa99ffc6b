#include "quasi_static/newton.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "core/dense_lu.hpp"
#include "core/errors.hpp"
#include "laws/pair_stiffness.hpp"

namespace flexdem::quasi_static {

namespace {

// Modified Newton (cholesky): a step that lowers the residual 2-norm by less than this factor
// makes the next iteration factor the tangent afresh.
constexpr double kRefactorRatio = 0.25;
// A step shortened so that no support overlap grows by more than max_approach: that step and
// this many halvings less one are tried, and the best is taken.
constexpr int kClippedTries = 6;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// x = G^-1 g for the rigid modes' small matrices, which are definite while the beam has
/// particles off every axis.
template <int N>
void solve_modes(const double (&G)[N][N], const double (&g)[N], double (&x)[N]) {
  if (!dense_solve<N>(G, g, x))
    throw NumericalError("the static solve's rigid-mode constraints are singular (a beam on one line?)");
}

}  // namespace

DriftModes::DriftModes(const Particles& p, const std::vector<std::uint8_t>& owned,
                       const std::vector<double>* q)
    : p_(p), q_(q), owned_(owned) {
  // Over every particle: each rank sums the particles it owns (with MPI it may hold ghosts too,
  // quasi_static/slab.hpp), then the ranks' sums are added.
  auto own = [&](std::size_t a) { return owned_.empty() || owned_[a] != 0; };
  double M = 0, mx = 0, my = 0, mz = 0;
  for (std::size_t a = 0; a < p.size(); ++a) {
    if (!own(a)) continue;
    const double mass = p.mass(a);
    M += mass, mx += mass * px(a), my += mass * py(a), mz += mass * pz(a);
  }
  M = mpi_sum(M), mx = mpi_sum(mx), my = mpi_sum(my), mz = mpi_sum(mz);
  X_ = mx / M, Y_ = my / M, Z_ = mz / M;
  // Gram matrix G = N^T M N of the modes.
  for (int r = 0; r < kModes; ++r)
    for (int c = 0; c < kModes; ++c) G_[r][c] = 0;
  for (std::size_t a = 0; a < p.size(); ++a) {
    if (!own(a)) continue;
    double n[kModes][6];
    mode(a, n);
    const double w[6] = {p.mass(a), p.mass(a), p.mass(a), p.inertia(a), p.inertia(a), p.inertia(a)};
    for (int r = 0; r < kModes; ++r)
      for (int c = 0; c < kModes; ++c)
        for (int d = 0; d < 6; ++d) G_[r][c] += n[r][d] * w[d] * n[c][d];
  }
  for (int r = 0; r < kModes; ++r)
    for (int c = 0; c < kModes; ++c) G_[r][c] = mpi_sum(G_[r][c]);
}

void DriftModes::mode(std::size_t a, double (&n)[kModes][6]) const {
  const double dx = px(a) - X_, dy = py(a) - Y_, dz = pz(a) - Z_;
  const double modes[kModes][6] = {
      {1, 0, 0, 0, 0, 0},      // translation in x
      {0, 1, 0, 0, 0, 0},      // translation in y
      {-dy, dx, 0, 0, 0, 1},   // yaw: turn about z through the centre of mass
      {0, -dz, dy, 1, 0, 0},   // roll: turn about x through the centre of mass
  };
  for (int k = 0; k < kModes; ++k)
    for (int d = 0; d < 6; ++d) n[k][d] = modes[k][d];
}

void DriftModes::project_displacement(std::vector<double>& q) const {
  // q <- q - N G^-1 N^T M q: the rigid part of q (in the mass metric) removed, as the explicit
  // drift removal removes the rigid part of the velocities (tests_virtual/bending.cpp).
  double g[kModes], x[kModes];
  for (int k = 0; k < kModes; ++k) g[k] = apply(q, k);
  solve_modes<kModes>(G_, g, x);
  for (std::size_t a = 0; a < p_.size(); ++a) {
    double n[kModes][6];
    mode(a, n);
    for (int d = 0; d < 6; ++d)
      for (int k = 0; k < kModes; ++k) q[6 * a + d] -= n[k][d] * x[k];
  }
}

void DriftModes::constraint(int k, std::vector<double>& c) const {
  c.assign(6 * p_.size(), 0.0);
  for (std::size_t a = 0; a < p_.size(); ++a) {
    double n[kModes][6];
    mode(a, n);
    for (int d = 0; d < 6; ++d) c[6 * a + d] = n[k][d] * (d < 3 ? p_.mass(a) : p_.inertia(a));
  }
}

double DriftModes::apply(const std::vector<double>& q, int k) const {
  auto own = [&](std::size_t a) { return owned_.empty() || owned_[a] != 0; };
  double v = 0;
  for (std::size_t a = 0; a < p_.size(); ++a) {
    if (!own(a)) continue;
    double n[kModes][6];
    mode(a, n);
    for (int d = 0; d < 6; ++d) v += n[k][d] * (d < 3 ? p_.mass(a) : p_.inertia(a)) * q[6 * a + d];
  }
  return mpi_sum(v);
}

void DriftModes::project_load(std::vector<double>& f) const {
  // f <- f - M N G^-1 N^T f: the loads of the constraints (their Lagrange multipliers) taken
  // out, the resultant spread as a rigid acceleration field would be.
  auto own = [&](std::size_t a) { return owned_.empty() || owned_[a] != 0; };
  double g[kModes] = {}, x[kModes];
  for (std::size_t a = 0; a < p_.size(); ++a) {
    if (!own(a)) continue;
    double n[kModes][6];
    mode(a, n);
    for (int k = 0; k < kModes; ++k)
      for (int d = 0; d < 6; ++d) g[k] += n[k][d] * f[6 * a + d];
  }
  for (double& v : g) v = mpi_sum(v);
  solve_modes<kModes>(G_, g, x);
  for (std::size_t a = 0; a < p_.size(); ++a) {
    if (!own(a)) continue;
    double n[kModes][6];
    mode(a, n);
    for (int d = 0; d < 6; ++d) {
      const double w = d < 3 ? p_.mass(a) : p_.inertia(a);
      for (int k = 0; k < kModes; ++k) f[6 * a + d] -= w * n[k][d] * x[k];
    }
  }
}

NewtonResult equilibrate(const Model& m, const State& s, const System& sys, const Layout& layout,
                         LinearSolver& solver, const NewtonOptions& opt,
                         const std::function<double(const Evaluation&)>& reference_N,
                         std::vector<double>& q, SecantMemory* secants) {
  (void)m;
  const Particles& p = s.particles;
  const std::size_t n = p.size();
  const std::vector<std::uint8_t> owned = mpi_size() > 1 ? layout.owned : std::vector<std::uint8_t>{};
  const DriftModes drift(p, owned);
  auto own = [&](std::size_t a) { return owned.empty() || owned[a] != 0; };
  // Means over every particle: each rank sums those it owns (n_all of them in all).
  const double n_all = static_cast<double>(layout.rank_begin.back());
  double r_mean = 0;
  for (std::size_t a = 0; a < n; ++a)
    if (own(a)) r_mean += p.radius[a] / n_all;
  r_mean = mpi_sum(r_mean);

  NewtonResult res;
  // Residual measures of a load vector (already projected): the max norm of the convergence test
  // and the 2-norm of the line search, both over the owned particles, then over the ranks.
  auto norms = [&](const std::vector<double>& f, double& inf, double& two) {
    double mx = 0, s2 = 0;
    for (std::size_t a = 0; a < n; ++a) {
      if (!own(a)) continue;
      const double* fa = &f[6 * a];
      const double F = std::sqrt(fa[0] * fa[0] + fa[1] * fa[1] + fa[2] * fa[2]);
      const double M = std::sqrt(fa[3] * fa[3] + fa[4] * fa[4] + fa[5] * fa[5]) / r_mean;
      mx = std::max({mx, F, M});
      s2 += F * F + M * M;
    }
    two = std::sqrt(mpi_sum(s2));
    inf = mpi_max(mx);
  };
  auto evaluate = [&](const std::vector<double>& qq, Evaluation& ev, bool tangent) {
    const auto t0 = std::chrono::steady_clock::now();
    sys.evaluate(qq, tangent, ev, owned);
    if (mpi_size() > 1)
      for (Vec3& f : ev.body_force) f = Vec3{mpi_sum(f.x), mpi_sum(f.y), mpi_sum(f.z)};
    // The constraints' reactions with the modes at the trial positions: the residual is then
    // the one the converged state shows when evaluated afresh.
    if (opt.remove_drift) DriftModes(p, owned, &qq).project_load(ev.load);
    res.seconds_evaluation += seconds_since(t0);
  };

  if (opt.remove_drift) drift.project_displacement(q);
  Evaluation ev;
  evaluate(q, ev, true);
  double inf = 0, two = 0;
  norms(ev.load, inf, two);
  // Ground stiffness: a fraction of the mean translational and rotational pair stiffness per unit
  // mass and inertia (the pair blocks' diagonals).
  double kt = 0, kr = 0, npair = 0;
  for (const PairTangent& b : ev.pairs) {
    double t, r;
    laws::pair_tangent_traces(b.point, t, r);
    if (t <= 0) continue;
    kt += t / 3, kr += r / 3, npair += 1;
  }
  kt = mpi_sum(kt), kr = mpi_sum(kr), npair = mpi_sum(npair);
  double mmean = 0, imean = 0;
  for (std::size_t a = 0; a < n; ++a)
    if (own(a)) mmean += p.mass(a) / n_all, imean += p.inertia(a) / n_all;
  mmean = mpi_sum(mmean), imean = mpi_sum(imean);
  const double kt_mean = npair > 0 ? kt / npair : 1.0, kr_mean = npair > 0 ? kr / npair : 1.0;
  std::vector<double> ground(6 * n);
  for (std::size_t a = 0; a < n; ++a)
    for (int c = 0; c < 6; ++c)
      ground[6 * a + c] = c < 3 ? opt.ground * kt_mean * p.mass(a) / mmean
                                : opt.ground * std::max(kr_mean, 1e-300) * p.inertia(a) / imean;

  std::vector<double> dq, qt, ck;
  std::vector<double> Z[DriftModes::kModes];
  Evaluation trial;
  const bool direct = solver.method() == "cholesky";
  if (!direct && opt.remove_drift) {
    // The iterative methods solve the constrained step themselves (LinearSolver::
    // set_constraints): no solve per constraint.
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::vector<double>> C(DriftModes::kModes);
    for (int k = 0; k < DriftModes::kModes; ++k) drift.constraint(k, C[k]);
    solver.set_constraints(C);  // (a kept hierarchy's M^-1 C: preconditioner work)
    res.seconds_assembly += seconds_since(t0);
  }
  bool refactor = false;
  int since_factor = 0;
  if (secants) secants->forget_point();  // a new system: its residuals start afresh
  // The secants' inner product: that of the line search's 2-norm (forces, and moments over the
  // mean radius).
  const SecantMemory::Dot wdot = [&](const std::vector<double>& a, const std::vector<double>& b) {
    const double w = 1.0 / (r_mean * r_mean);
    double t = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!own(i)) continue;
      for (int c = 0; c < 6; ++c) t += a[6 * i + c] * b[6 * i + c] * (c < 3 ? 1.0 : w);
    }
    return mpi_sum(t);
  };
  const bool debug = std::getenv("FLEXDEM_NEWTON_DEBUG") != nullptr;
  for (;;) {
    const double ref = std::max(reference_N(ev), 1e-300);
    if (!std::isfinite(inf))
      throw NumericalError(fmt::format(
          "the static solve diverged: after {} Newton iterations the residual is not finite",
          res.iterations));
    res.residual_N = inf;
    res.residual_rel = inf / ref;
    if (inf <= opt.tolerance * ref) break;
    // (Every rank asks, and all stop if one was asked: a signal need not reach them all.)
    if (opt.stop_requested && mpi_max(opt.stop_requested() ? 1.0 : 0.0) > 0)
      throw Stopped(res.iterations);
    if (res.iterations >= opt.max_iterations)
      throw NumericalError(fmt::format(
          "the static solve did not converge: after {} Newton iterations the largest residual "
          "force is {:.3g} N, {:.3g} of the support force {:.3g} N (tolerance {:.3g})",
          res.iterations, inf, inf / ref, ref, opt.tolerance));
    constexpr int K = DriftModes::kModes;
    auto t0 = std::chrono::steady_clock::now();
    if (direct) {
      // Modified Newton on the factored tangent with the supports' contacts updated
      // (LinearSolver::factor): a new factor only when there is none or the last step's rate
      // was poor.
      if (!solver.has_factor() || refactor) {
        if (ev.pairs.empty()) evaluate(q, ev, true);  // a trial point's evaluation: no blocks
        std::map<int, std::vector<double>> kept;
        if (opt.remove_drift)
          for (int k = 0; k < K; ++k) drift.constraint(k, kept[k]);
        solver.factor(ev, ground, kept);
        std::vector<PairTangent>().swap(ev.pairs);  // in the factor now: not kept
        std::vector<SelfBlock>().swap(ev.selves);
        ++res.factorizations;
        if (debug)
          fmt::print(stderr, "newton {}: factor ({} support springs)\n", res.iterations,
                     ev.springs.size());
        refactor = false;
        since_factor = 0;
        if (secants) secants->clear();
      }
      solver.update_supports(ev);
      res.seconds_assembly += seconds_since(t0);
      t0 = std::chrono::steady_clock::now();
      const int subs = solver.substitutions();
      solver.apply(ev.load, dq);
      // Z = P^-1 C from the kept K_f^-1 C: the constraint vectors move with the particles by
      // about 1e-3 of their size over a test, and any Z keeps the constraints exactly.
      if (opt.remove_drift)
        for (int k = 0; k < K; ++k) {
          drift.constraint(k, ck);
          solver.apply_kept(k, ck, Z[k]);
        }
      res.linear_iterations += solver.substitutions() - subs;
      ++since_factor;
    } else {
      if (ev.pairs.empty()) evaluate(q, ev, true);  // a trial point's evaluation: no blocks
      // The solver takes the pair tangents over (no copy): they are not kept here through the
      // line search.
      solver.assemble_taking_pairs(ev, ground);
      std::vector<SelfBlock>().swap(ev.selves);
      res.seconds_assembly += seconds_since(t0);
      // Inexact Newton (a forcing term, as Eisenstat and Walker's): the linear solve needs to be
      // only as accurate as the remaining distance to the tolerance, with a safety factor of 10,
      // and no more accurate than the Newton step itself can be, `forcing` (newton.hpp); no
      // looser than 1e-2, no tighter than linear_rtol.
      solver.set_rtol(std::clamp(std::max(opt.forcing, 0.1 * opt.tolerance * ref / inf),
                                 opt.linear_rtol, 1e-2));
      t0 = std::chrono::steady_clock::now();
      LinearStats ls = solver.solve(ev.load, dq);
      solver.release_operator();  // the next tangent comes with the line search's full step
      res.factorizations += ls.refactored;
      res.linear_iterations += ls.iterations;
      if (debug)
        fmt::print(stderr, "newton {}: linear {} iterations{}, set-up {:.3f} s, solve {:.3f} s\n",
                   res.iterations + 1, ls.iterations, ls.refactored ? " (fresh)" : "",
                   ls.seconds_setup, ls.seconds_solve);
    }
    if (opt.remove_drift && direct) {
      // The step of the constrained problem (the KKT system [K C; C^T 0]) by its range-space
      // form: with K Z = C and S = C^T Z,
      //   dq <- dq - Z S^-1 C^T dq,
      // so C^T dq = 0: the step keeps the mean x and y displacement and the rigid yaw and roll
      // at zero.
      double S[K][K], g[K], l[K];
      for (int k = 0; k < K; ++k) g[k] = drift.apply(dq, k);
      for (int r = 0; r < K; ++r)
        for (int k = 0; k < K; ++k) S[r][k] = drift.apply(Z[k], r);
      solve_modes<K>(S, g, l);
      for (std::size_t c = 0; c < dq.size(); ++c)
        for (int k = 0; k < K; ++k) dq[c] -= Z[k][c] * l[k];
    }
    // The factor's step corrected by the secants of the last iterations (secant_memory.hpp);
    // the plain step is kept in case the corrected one does worse.
    std::vector<double> dq_plain;
    bool corrected = false;
    if (direct && secants) {
      dq_plain = dq;
      corrected = secants->correct(ev.load, dq, wdot);
    }
    res.seconds_linear += seconds_since(t0);
    ++res.iterations;
    // Line search on the 2-norm of the residual, from a step no longer than lets any support
    // overlap grow by max_approach (system.hpp: a contact at first touch has no stiffness yet,
    // and the step onto it is unbounded).
    double alpha = 1.0;
    bool clipped = false;
    if (opt.max_approach_m > 0) {
      // (Over the particles this rank holds; the largest over the ranks.)
      const double grow = mpi_max(sys.support_approach(q, dq));
      if (grow > opt.max_approach_m) alpha = opt.max_approach_m / grow, clipped = true;
    }
    // The tangent blocks are needed only where a matrix is made (above): trial points go
    // without them, but for the full step of the iterative methods, which nearly always becomes
    // the next iterate, whose tangent they need (its second evaluation then falls away: the
    // loads are the same either way).
    auto try_step = [&](double a, std::vector<double>& qa, Evaluation& ea, double& inf_a,
                        double& two_a, bool tangent = false) {
      qa = q;
      for (std::size_t k = 0; k < qa.size(); ++k) qa[k] += a * dq[k];
      if (opt.remove_drift) drift.project_displacement(qa);
      evaluate(qa, ea, tangent);
      norms(ea.load, inf_a, two_a);
      if (!std::isfinite(two_a)) two_a = inf_a = std::numeric_limits<double>::infinity();
    };
    bool taken = false;
    double inf_t = 0, two_t = 0;
    if (clipped) {
      // A step onto supports not yet touching (the first increment, where the beam settles):
      // the residual along it is not monotone (the upper support's overlap relieved, the lower
      // ones' grown), so the best of the clipped step and its halvings is taken.
      std::vector<double> qb;
      Evaluation eb;
      double inf_b = 0, two_b = std::numeric_limits<double>::infinity(), alpha_b = alpha;
      for (int j = 0; j < kClippedTries; ++j, alpha *= 0.5) {
        try_step(alpha, qt, trial, inf_t, two_t);
        if (two_t < two_b) qb.swap(qt), std::swap(eb, trial), inf_b = inf_t, two_b = two_t, alpha_b = alpha;
      }
      if (two_b < two) {
        qt.swap(qb), std::swap(trial, eb), inf_t = inf_b, two_t = two_b, alpha = alpha_b;
        taken = true;
      }
    }
    if (corrected && !clipped) {
      // A corrected step that raises the residual: the factor's own step, without the pairs.
      try_step(1.0, qt, trial, inf_t, two_t);
      if (!(two_t < (1.0 - 1e-4) * two)) {
        dq.swap(dq_plain);
        secants->drop_pairs();
        corrected = false;
      } else {
        taken = true;
      }
    }
    for (int h = 0; !taken && h <= opt.max_halvings; ++h, alpha *= 0.5) {
      try_step(alpha, qt, trial, inf_t, two_t, !direct && h == 0 && alpha == 1.0);
      if (!std::isfinite(two_t)) continue;  // too long a step: halve it
      const bool lower = two_t < (1.0 - 1e-4 * alpha) * two;
      if (!lower && h == opt.max_halvings && direct && since_factor > 0) {
        // No step along the direction of a stale factor lowers the residual: factor the
        // tangent here and try again.
        refactor = true;
        break;
      }
      // Otherwise the last halving is taken whatever it gives: the iteration limit then ends a
      // solve that makes no progress.
      if (lower || h == opt.max_halvings) taken = true;
      if (taken) break;
    }
    if (!taken) {
      if (debug) {
        double dmax = 0;
        for (double v : dq) dmax = std::max(dmax, std::fabs(v));
        fmt::print(stderr, "newton {}: no lower point (clipped {}, largest |dq| {:.3g}), refactor\n",
                   res.iterations, clipped, dmax);
      }
      if (secants) secants->forget_point();
      continue;
    }
    if (debug)
      fmt::print(stderr,
                 "newton {}: alpha {:.3g}{} inf {:.3g} -> {:.3g}, two {:.3g} -> {:.3g}, touching "
                 "contacts {} support {}\n",
                 res.iterations, alpha, clipped ? " (clipped)" : "", inf, inf_t, two, two_t,
                 trial.active_contacts, trial.support_contacts);
    if (corrected && alpha == 1.0 && two_t > kRefactorRatio * two) {
      // A poor corrected step: the plain one may be better (one evaluation more, where a
      // refactor would cost a factorisation); the better of the two is taken.
      std::vector<double> qp;
      Evaluation ep;
      double inf_p = 0, two_p = 0;
      dq.swap(dq_plain);
      try_step(1.0, qp, ep, inf_p, two_p);
      if (two_p < two_t) {
        qt.swap(qp), std::swap(trial, ep), inf_t = inf_p, two_t = two_p;
        secants->drop_pairs();
      }
    }
    // A stale factor: modified Newton contracts by what P leaves out of the tangent; when a
    // full step does worse than kRefactorRatio, the next iteration factors afresh. (A step the
    // line search shortened is held back by a contact, which the support update of the next
    // iteration takes in without a new factor.)
    if (direct && since_factor > 0 && alpha == 1.0 && two_t > kRefactorRatio * two)
      refactor = true;
    if (secants && direct) {
      for (std::size_t c = 0; c < q.size(); ++c) dq[c] = qt[c] - q[c];  // the step taken
      secants->accepted(dq);
    }
    q.swap(qt);
    std::swap(ev, trial);
    inf = inf_t, two = two_t;
  }
  std::vector<PairTangent>().swap(ev.pairs);  // (the last full step's, of no further use)
  res.last = std::move(ev);
  return res;
}

}  // namespace flexdem::quasi_static
