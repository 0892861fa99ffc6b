#include "quasi_static/newton.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>

#include <fmt/format.h>

#include "core/errors.hpp"

namespace flexdem::quasi_static {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// x = S^-1 g for a 3 x 3 matrix (Cramer's rule; S is symmetric positive definite here).
void solve3(const double (&S)[3][3], const double (&g)[3], double (&x)[3]) {
  auto det = [](double a, double b, double c, double d, double e, double f, double gg, double h,
                double i) { return a * (e * i - f * h) - b * (d * i - f * gg) + c * (d * h - e * gg); };
  const double D = det(S[0][0], S[0][1], S[0][2], S[1][0], S[1][1], S[1][2], S[2][0], S[2][1], S[2][2]);
  for (int k = 0; k < 3; ++k) {
    double M[3][3];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) M[r][c] = c == k ? g[r] : S[r][c];
    x[k] = det(M[0][0], M[0][1], M[0][2], M[1][0], M[1][1], M[1][2], M[2][0], M[2][1], M[2][2]) / D;
  }
}

}  // namespace

DriftModes::DriftModes(const Particles& p, const std::vector<std::uint8_t>& owned)
    : p_(p), owned_(owned) {
  // Over every particle (the positions are replicated on every rank).
  double mx = 0, my = 0;
  for (std::size_t a = 0; a < p.size(); ++a) {
    const double mass = p.mass(a);
    M_ += mass, mx += mass * p.x[a], my += mass * p.y[a];
  }
  X_ = mx / M_, Y_ = my / M_;
  for (std::size_t a = 0; a < p.size(); ++a) {
    const double dx = p.x[a] - X_, dy = p.y[a] - Y_;
    Izz_ += p.mass(a) * (dx * dx + dy * dy) + p.inertia(a);
  }
}

void DriftModes::project_displacement(std::vector<double>& q) const {
  // The explicit drift removal's formulas (tests_virtual/bending.cpp) with velocities -> q.
  double ux = 0, uy = 0, Lz = 0;
  for (std::size_t a = 0; a < p_.size(); ++a) {
    const double mass = p_.mass(a);
    const double* qa = &q[6 * a];
    ux += mass * qa[0], uy += mass * qa[1];
    Lz += mass * ((p_.x[a] - X_) * qa[1] - (p_.y[a] - Y_) * qa[0]) + p_.inertia(a) * qa[5];
  }
  ux /= M_, uy /= M_;
  const double w = Lz / Izz_;
  for (std::size_t a = 0; a < p_.size(); ++a) {
    double* qa = &q[6 * a];
    qa[0] -= ux - w * (p_.y[a] - Y_);
    qa[1] -= uy + w * (p_.x[a] - X_);
    qa[5] -= w;
  }
}

void DriftModes::constraint(int k, std::vector<double>& c) const {
  c.assign(6 * p_.size(), 0.0);
  for (std::size_t a = 0; a < p_.size(); ++a) {
    const double mass = p_.mass(a);
    double* ca = &c[6 * a];
    if (k == 0) ca[0] = mass;
    if (k == 1) ca[1] = mass;
    if (k == 2) {
      ca[0] = -mass * (p_.y[a] - Y_), ca[1] = mass * (p_.x[a] - X_);
      ca[5] = p_.inertia(a);
    }
  }
}

double DriftModes::apply(const std::vector<double>& q, int k) const {
  double v = 0;
  for (std::size_t a = 0; a < p_.size(); ++a) {
    const double mass = p_.mass(a);
    const double* qa = &q[6 * a];
    if (k == 0) v += mass * qa[0];
    if (k == 1) v += mass * qa[1];
    if (k == 2) v += mass * ((p_.x[a] - X_) * qa[1] - (p_.y[a] - Y_) * qa[0]) + p_.inertia(a) * qa[5];
  }
  return v;
}

void DriftModes::project_load(std::vector<double>& f) const {
  auto own = [&](std::size_t a) { return owned_.empty() || owned_[a] != 0; };
  double fx = 0, fy = 0, mz = 0;
  for (std::size_t a = 0; a < p_.size(); ++a) {
    if (!own(a)) continue;
    const double* fa = &f[6 * a];
    fx += fa[0], fy += fa[1];
    mz += (p_.x[a] - X_) * fa[1] - (p_.y[a] - Y_) * fa[0] + fa[5];
  }
  fx = mpi_sum(fx), fy = mpi_sum(fy), mz = mpi_sum(mz);
  // The loads of the constraints: the resultant spread as a rigid acceleration field would be.
  const double ax = fx / M_, ay = fy / M_, alpha = mz / Izz_;
  for (std::size_t a = 0; a < p_.size(); ++a) {
    if (!own(a)) continue;
    const double mass = p_.mass(a);
    double* fa = &f[6 * a];
    fa[0] -= mass * (ax - alpha * (p_.y[a] - Y_));
    fa[1] -= mass * (ay + alpha * (p_.x[a] - X_));
    fa[5] -= p_.inertia(a) * alpha;
  }
}

NewtonResult equilibrate(const Model& m, const State& s, const System& sys, const Layout& layout,
                         LinearSolver& solver, const NewtonOptions& opt,
                         const std::function<double(const Evaluation&)>& reference_N,
                         std::vector<double>& q) {
  (void)m;
  const Particles& p = s.particles;
  const std::size_t n = p.size();
  const std::vector<std::uint8_t>& owned = mpi_size() > 1 ? layout.owned : std::vector<std::uint8_t>{};
  const DriftModes drift(p, owned);
  double r_mean = 0;
  for (std::size_t a = 0; a < n; ++a) r_mean += p.radius[a] / static_cast<double>(n);
  auto own = [&](std::size_t a) { return owned.empty() || owned[a] != 0; };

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
  auto evaluate = [&](const std::vector<double>& qq, Evaluation& ev) {
    const auto t0 = std::chrono::steady_clock::now();
    sys.evaluate(qq, true, ev, owned);
    if (mpi_size() > 1)
      for (Vec3& f : ev.body_force) f = Vec3{mpi_sum(f.x), mpi_sum(f.y), mpi_sum(f.z)};
    if (opt.remove_drift) drift.project_load(ev.load);
    res.seconds_evaluation += seconds_since(t0);
  };

  if (opt.remove_drift) drift.project_displacement(q);
  Evaluation ev;
  evaluate(q, ev);
  double inf = 0, two = 0;
  norms(ev.load, inf, two);
  // Ground stiffness: a fraction of the mean translational and rotational pair stiffness per unit
  // mass and inertia (the pair blocks' diagonals).
  double kt = 0, kr = 0, npair = 0;
  for (const PairBlock& b : ev.pairs) {
    const double t = b.K[0][0] + b.K[1][1] + b.K[2][2];
    if (t <= 0) continue;
    kt += t / 3, kr += (b.K[3][3] + b.K[4][4] + b.K[5][5]) / 3, npair += 1;
  }
  kt = mpi_sum(kt), kr = mpi_sum(kr), npair = mpi_sum(npair);
  double mmean = 0, imean = 0;
  for (std::size_t a = 0; a < n; ++a)
    mmean += p.mass(a) / static_cast<double>(n), imean += p.inertia(a) / static_cast<double>(n);
  const double kt_mean = npair > 0 ? kt / npair : 1.0, kr_mean = npair > 0 ? kr / npair : 1.0;
  std::vector<double> ground(6 * n);
  for (std::size_t a = 0; a < n; ++a)
    for (int c = 0; c < 6; ++c)
      ground[6 * a + c] = c < 3 ? opt.ground * kt_mean * p.mass(a) / mmean
                                : opt.ground * std::max(kr_mean, 1e-300) * p.inertia(a) / imean;

  std::vector<double> dq, qt, ck;
  std::vector<double> Z[3];
  Evaluation trial;
  for (;;) {
    const double ref = std::max(reference_N(ev), 1e-300);
    res.residual_N = inf;
    res.residual_rel = inf / ref;
    if (inf <= opt.tolerance * ref) break;
    if (res.iterations >= opt.max_iterations)
      throw NumericalError(fmt::format(
          "the static solve did not converge: after {} Newton iterations the largest residual "
          "force is {:.3g} N, {:.3g} of the support force {:.3g} N (tolerance {:.3g})",
          res.iterations, inf, inf / ref, ref, opt.tolerance));
    auto t0 = std::chrono::steady_clock::now();
    solver.assemble(ev, ground);
    res.seconds_assembly += seconds_since(t0);
    // Inexact Newton: the linear solve needs to be only as accurate as the remaining distance
    // to the tolerance, with a safety factor of 10 (no looser than 1e-2, no tighter than
    // linear_rtol).
    solver.set_rtol(std::clamp(0.1 * opt.tolerance * ref / inf, opt.linear_rtol, 1e-2));
    t0 = std::chrono::steady_clock::now();
    LinearStats ls = solver.solve(ev.load, dq);
    res.factorizations += ls.refactored;
    res.linear_iterations += ls.iterations;
    if (opt.remove_drift) {
      // The step of the constrained problem (the KKT system [K C; C^T 0]) by its range-space
      // form: with K Z = C (one solve per constraint) and S = C^T Z,
      //   dq <- dq - Z S^-1 C^T dq,
      // so C^T dq = 0: the step keeps the mean x, y displacement and the rigid yaw at zero.
      // Any Z keeps the constraints exactly; its accuracy only sets how close the step is to
      // the constrained Newton step. So Z is solved once per equilibrium (the first tangent), to
      // 1e-6.
      double S[3][3], g[3];
      if (Z[0].empty()) {
        solver.set_rtol(1e-6);
        for (int k = 0; k < 3; ++k) {
          drift.constraint(k, ck);
          ls = solver.solve(ck, Z[k]);
          res.linear_iterations += ls.iterations;
        }
      }
      for (int k = 0; k < 3; ++k) g[k] = drift.apply(dq, k);
      for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) S[r][k] = drift.apply(Z[k], r);
      double l[3];
      solve3(S, g, l);
      for (std::size_t c = 0; c < dq.size(); ++c) dq[c] -= Z[0][c] * l[0] + Z[1][c] * l[1] + Z[2][c] * l[2];
    }
    res.seconds_linear += seconds_since(t0);
    ++res.iterations;
    // Backtracking line search on the 2-norm of the residual.
    double alpha = 1.0;
    for (int h = 0; h <= opt.max_halvings; ++h, alpha *= 0.5) {
      qt = q;
      for (std::size_t k = 0; k < qt.size(); ++k) qt[k] += alpha * dq[k];
      if (opt.remove_drift) drift.project_displacement(qt);
      evaluate(qt, trial);
      double inf_t, two_t;
      norms(trial.load, inf_t, two_t);
      // The last halving is taken whatever it gives: the iteration limit then ends a solve
      // that makes no progress.
      if (two_t < (1.0 - 1e-4 * alpha) * two || h == opt.max_halvings) {
        if (std::getenv("FLEXDEM_NEWTON_DEBUG"))
          fmt::print(stderr, "newton {}: alpha {:.3g} inf {:.3g} -> {:.3g}, two {:.3g} -> {:.3g}, active {} support {}\n",
                     res.iterations, alpha, inf, inf_t, two, two_t, trial.active_contacts, trial.support_contacts);
        q.swap(qt);
        std::swap(ev, trial);
        inf = inf_t, two = two_t;
        break;
      }
    }
  }
  res.last = std::move(ev);
  return res;
}

}  // namespace flexdem::quasi_static
