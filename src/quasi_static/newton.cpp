#include "quasi_static/newton.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>

#include <fmt/format.h>

#include "core/errors.hpp"
#include "core/stopwatch.hpp"
#include "quasi_static/petsc_env.hpp"

namespace flexdem::quasi_static {

namespace {

// A step shortened so that no support overlap grows by more than max_approach: that step and
// this many halvings less one are tried, and the best is taken.
constexpr int kClippedTries = 6;
// A prescribed particle's rows in the Jacobian: this many times the mean pair stiffness on its
// diagonal, and nothing on its right-hand side. The step on the free particles is then that of
// the system with the prescribed ones held, up to the coupling left through the large diagonal,
// about (pair stiffness) / (this) of a free row's: the residual, which is exact, contracts by
// about 1e-3 per iteration more than it would with the exact elimination (the same order as the
// geometric stiffness the tangent leaves out, system.hpp). The prescribed rows' step is then
// set to zero, so that they keep exactly the displacement the predictor gave them.
constexpr double kPrescribedStiffness = 1e3;
// The ground stiffness of a particle no bond holds, relative to the mean pair stiffness
// (Newton::ground_stiffness).
constexpr double kLooseGround = 1e-4;

/// [n] 1 for each particle that no intact bond holds while others are held: debris of a
/// fracture, left out of the rigid modes and held by kLooseGround (Newton::ground_stiffness).
/// Empty when none is, or when no particle has a bond (a packing of contacts alone). With MPI
/// only the particles this rank owns are judged (owned empty: every particle): a ghost's bonds
/// to particles beyond the slab are not held here, and the modes count owned particles only.
std::vector<std::uint8_t> loose_particles(const State& s, const std::vector<std::uint8_t>& owned) {
  std::vector<std::uint8_t> loose = held_by_bonds(s);
  std::size_t held = 0, n_loose = 0;
  for (std::size_t a = 0; a < loose.size(); ++a) {
    held += loose[a];
    loose[a] = (owned.empty() || owned[a] != 0) && !loose[a] ? 1 : 0;
    n_loose += loose[a];
  }
  // (Whether any rank has debris or bonds is not asked: a rank without debris passes none.)
  if (held == 0 || n_loose == 0) loose.clear();
  return loose;
}
// A full step along a fallback-bearing direction that lowers the residual 2-norm by less than
// this factor: the fallback is tried too, and the better taken.
constexpr double kPoorContraction = 0.25;


/// A point of the line search: the iterate, its evaluation and its residual's norms.
struct Point {
  std::vector<double> q;
  Evaluation ev;
  double inf = 0, two = 0;  // max norm (convergence), 2-norm (line search)
};

class Newton {
 public:
  Newton(const State& s, const System& sys, const Layout& layout, TangentInverse& inv,
         const NewtonOptions& opt)
      : p_(s.particles),
        sys_(sys),
        inv_(inv),
        opt_(opt),
        owned_(mpi_size() > 1 ? layout.owned : std::vector<std::uint8_t>{}),
        loose_(loose_particles(s, owned_)),
        drift_(p_, owned_, nullptr, loose_) {
    // Prescribed particles (a grip's) keep the displacement the predictor gave them.
    for (std::size_t a = 0; a < p_.size(); ++a)
      if (p_.motion[a] == Motion::prescribed) {
        if (fixed_.empty()) fixed_.assign(p_.size(), 0);
        fixed_[a] = 1;
      }
    if (!fixed_.empty() && opt.remove_drift)
      throw std::logic_error("equilibrate: prescribed particles hold the rigid modes; no remove_drift with them");
    // Means over every particle: each rank sums those it owns (n_all of them in all).
    const double n_all = static_cast<double>(layout.total_rows());
    for (std::size_t a = 0; a < p_.size(); ++a)
      if (own(a)) r_mean_ += p_.radius[a] / n_all;
    r_mean_ = mpi_sum(r_mean_);
    n_all_ = n_all;
  }

  NewtonResult run(const std::function<double(const Evaluation&)>& reference_N, std::vector<double>& q);

 private:
  bool own(std::size_t a) const { return owned_.empty() || owned_[a] != 0; }
  bool fixed(std::size_t a) const { return !fixed_.empty() && fixed_[a] != 0; }
  /// The right-hand side of the step: the residual without the prescribed particles' rows (their
  /// loads are the grips' reactions).
  const std::vector<double>& rhs(const std::vector<double>& f);
  /// The step's prescribed rows set to zero.
  void hold_prescribed(std::vector<double>& dq) const;
  void norms(const std::vector<double>& f, double& inf, double& two) const;
  void evaluate(const std::vector<double>& q, Evaluation& ev, bool tangent);
  void ground_stiffness(const Evaluation& ev);
  double dot(const std::vector<double>& a, const std::vector<double>& b) const;
  /// The point q + a dq, the drift removed, evaluated.
  void try_step(const Point& from, double a, const std::vector<double>& dq, Point& out, bool tangent);
  /// The line search from `x` along dq (and the fallback): true with `next` set when it took a
  /// step, false (and `refresh` set when the inverse should make a fresher tangent) when not.
  bool line_search(const Point& x, std::vector<double>& dq, std::vector<double>& fallback,
                   Point& next, bool& refresh, bool& fell_back);

  const Particles& p_;
  const System& sys_;
  TangentInverse& inv_;
  const NewtonOptions& opt_;
  const std::vector<std::uint8_t> owned_;  // empty: every particle (one process)
  std::vector<std::uint8_t> fixed_;        // [n] 1: prescribed; empty: none
  std::vector<double> rhs_;
  const std::vector<std::uint8_t> loose_;  // [n] 1: no intact bond holds it; empty: none
  const DriftModes drift_;
  double r_mean_ = 0, n_all_ = 0;
  std::vector<double> ground_;
  NewtonResult res_;
  bool debug_ = std::getenv("FLEXDEM_NEWTON_DEBUG") != nullptr;
};

// Residual measures of a load vector (already projected): the max norm of the convergence test
// and the 2-norm of the line search, both over the owned particles, then over the ranks.
void Newton::norms(const std::vector<double>& f, double& inf, double& two) const {
  double mx = 0, s2 = 0;
  for (std::size_t a = 0; a < p_.size(); ++a) {
    if (!own(a) || fixed(a)) continue;
    const double* fa = &f[6 * a];
    const double F = std::sqrt(fa[0] * fa[0] + fa[1] * fa[1] + fa[2] * fa[2]);
    const double M = std::sqrt(fa[3] * fa[3] + fa[4] * fa[4] + fa[5] * fa[5]) / r_mean_;
    mx = std::max({mx, F, M});
    s2 += F * F + M * M;
  }
  two = std::sqrt(mpi_sum(s2));
  inf = mpi_max(mx);
  if (debug_) {  // where the largest residual sits (FLEXDEM_NEWTON_DEBUG; this rank's particles)
    std::size_t at = 0;
    double best = -1;
    for (std::size_t a = 0; a < p_.size(); ++a) {
      if (!own(a) || fixed(a)) continue;
      const double* fa = &f[6 * a];
      const double F = std::sqrt(fa[0] * fa[0] + fa[1] * fa[1] + fa[2] * fa[2]);
      const double M = std::sqrt(fa[3] * fa[3] + fa[4] * fa[4] + fa[5] * fa[5]) / r_mean_;
      if (std::max(F, M) > best) best = std::max(F, M), at = a;
    }
    if (best >= 0)
      fmt::print(stderr, "  largest residual on particle {}: F ({:.3g}, {:.3g}, {:.3g}) N, M/r_mean "
                         "({:.3g}, {:.3g}, {:.3g}) N\n",
                 p_.id[at], f[6 * at], f[6 * at + 1], f[6 * at + 2], f[6 * at + 3] / r_mean_,
                 f[6 * at + 4] / r_mean_, f[6 * at + 5] / r_mean_);
  }
}

// The inner product of that 2-norm (forces, and moments over the mean radius): the secants'.
double Newton::dot(const std::vector<double>& a, const std::vector<double>& b) const {
  const double w = 1.0 / (r_mean_ * r_mean_);
  double t = 0;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    if (!own(i)) continue;
    for (int c = 0; c < 6; ++c) t += a[6 * i + c] * b[6 * i + c] * (c < 3 ? 1.0 : w);
  }
  return mpi_sum(t);
}

void Newton::evaluate(const std::vector<double>& q, Evaluation& ev, bool tangent) {
  const auto t0 = std::chrono::steady_clock::now();
  sys_.evaluate(q, tangent, ev, owned_);
  if (mpi_size() > 1)
    for (Vec3& f : ev.body_force) f = Vec3{mpi_sum(f.x), mpi_sum(f.y), mpi_sum(f.z)};
  // The constraints' reactions with the modes at the trial positions: the residual is then the
  // one the converged state shows when evaluated afresh.
  if (opt_.remove_drift) DriftModes(p_, owned_, &q, loose_).project_load(ev.load);
  res_.seconds_evaluation += seconds_since(t0);
}

// A fraction of the mean translational and rotational pair stiffness per unit mass and inertia.
void Newton::ground_stiffness(const Evaluation& ev) {
  const MeanPairStiffness k = mean_pair_stiffness(ev.pairs);
  double mmean = 0, imean = 0;
  for (std::size_t a = 0; a < p_.size(); ++a)
    if (own(a)) mmean += p_.mass(a) / n_all_, imean += p_.inertia(a) / n_all_;
  mmean = mpi_sum(mmean), imean = mpi_sum(imean);
  const double kt_mean = k.pairs > 0 ? k.translational : 1.0, kr_mean = k.pairs > 0 ? k.rotational : 1.0;
  ground_.resize(6 * p_.size());
  for (std::size_t a = 0; a < p_.size(); ++a)
    for (int c = 0; c < 6; ++c)
      ground_[6 * a + c] = c < 3 ? opt_.ground * kt_mean * p_.mass(a) / mmean
                                 : opt_.ground * std::max(kr_mean, 1e-300) * p_.inertia(a) / imean;
  // Debris (loose_particles): held by contacts alone, or by none, it is free to roll about the
  // line through two of them and, with fewer than three, to slide; at the ground stiffness above
  // those modes make the step ill-posed. kLooseGround in the tangent (not in the residual: no
  // force holds debris) keeps the step well posed; where nothing pushes the particle its
  // residual is zero and it goes where the steps take it, within the beam's own motion.
  for (std::size_t a = 0; a < loose_.size(); ++a)
    if (loose_[a] && !fixed(a))
      for (int c = 0; c < 6; ++c)
        ground_[6 * a + c] = kLooseGround * (c < 3 ? kt_mean * p_.mass(a) / mmean
                                                   : std::max(kr_mean, 1e-300) * p_.inertia(a) / imean);
  for (std::size_t a = 0; a < p_.size(); ++a)
    if (fixed(a))
      for (int c = 0; c < 6; ++c)
        ground_[6 * a + c] = kPrescribedStiffness * (c < 3 ? kt_mean : std::max(kr_mean, 1e-300));
}

const std::vector<double>& Newton::rhs(const std::vector<double>& f) {
  if (fixed_.empty()) return f;
  rhs_ = f;
  for (std::size_t a = 0; a < p_.size(); ++a)
    if (fixed(a)) std::fill(rhs_.begin() + static_cast<std::ptrdiff_t>(6 * a), rhs_.begin() + static_cast<std::ptrdiff_t>(6 * a + 6), 0.0);
  return rhs_;
}

void Newton::hold_prescribed(std::vector<double>& dq) const {
  if (fixed_.empty() || dq.empty()) return;
  for (std::size_t a = 0; a < p_.size(); ++a)
    if (fixed(a)) std::fill(dq.begin() + static_cast<std::ptrdiff_t>(6 * a), dq.begin() + static_cast<std::ptrdiff_t>(6 * a + 6), 0.0);
}

void Newton::try_step(const Point& from, double a, const std::vector<double>& dq, Point& out,
                      bool tangent) {
  out.q = from.q;
  for (std::size_t k = 0; k < out.q.size(); ++k) out.q[k] += a * dq[k];
  if (opt_.remove_drift) drift_.project_displacement(out.q);
  evaluate(out.q, out.ev, tangent);
  norms(out.ev.load, out.inf, out.two);
  if (!std::isfinite(out.two)) out.two = out.inf = std::numeric_limits<double>::infinity();
}

bool Newton::line_search(const Point& x, std::vector<double>& dq, std::vector<double>& fallback,
                         Point& next, bool& refresh, bool& fell_back) {
  refresh = fell_back = false;
  // From a step no longer than lets any support overlap grow by max_approach (system.hpp: a
  // contact at first touch has no stiffness yet, and the step onto it is unbounded).
  double alpha = 1.0;
  bool clipped = false;
  if (opt_.max_approach_m > 0) {
    // (Over the particles this rank holds; the largest over the ranks.)
    const double grow = mpi_max(sys_.support_approach(x.q, dq));
    if (grow > opt_.max_approach_m) alpha = opt_.max_approach_m / grow, clipped = true;
  }
  bool taken = false;
  if (clipped) {
    // A step onto supports not yet touching (the first increment, where the beam settles): the
    // residual along it is not monotone (the upper support's overlap relieved, the lower ones'
    // grown), so the best of the clipped step and its halvings is taken.
    Point best, trial;
    best.two = std::numeric_limits<double>::infinity();
    double alpha_b = alpha;
    for (int j = 0; j < kClippedTries; ++j, alpha *= 0.5) {
      try_step(x, alpha, dq, trial, false);
      if (trial.two < best.two) std::swap(best, trial), alpha_b = alpha;
    }
    if (best.two < x.two) {
      std::swap(next, best), alpha = alpha_b;
      taken = true;
    }
  }
  if (!fallback.empty() && !clipped) {
    // A step the fallback stands behind (the factor's step under the secants' correction) that
    // raises the residual: the fallback, without the correction.
    try_step(x, 1.0, dq, next, false);
    if (!(next.two < (1.0 - 1e-4) * x.two)) {
      dq.swap(fallback);
      fallback.clear();
      fell_back = true;
    } else {
      taken = true;
    }
  }
  // The tangent is needed only where the inverse makes one: trial points go without it, but for
  // the full step of an inverse that needs one at every iterate, which nearly always becomes the
  // next iterate (its second evaluation then falls away: the loads are the same either way).
  for (int h = 0; !taken && h <= opt_.max_halvings; ++h, alpha *= 0.5) {
    try_step(x, alpha, dq, next, inv_.tangent_at_full_step() && h == 0 && alpha == 1.0);
    if (!std::isfinite(next.two)) continue;  // too long a step: halve it
    const bool lower = next.two < (1.0 - 1e-4 * alpha) * x.two;
    if (!lower && h == opt_.max_halvings && inv_.stale()) {
      // No step along the direction of a stale tangent lowers the residual: a fresh one here,
      // and again.
      refresh = true;
      break;
    }
    // Otherwise the last halving is taken whatever it gives: the iteration limit then ends a
    // solve that makes no progress.
    if (lower || h == opt_.max_halvings) {
      taken = true;
      break;  // (before the loop halves alpha again)
    }
  }
  if (!taken) {
    if (debug_) {
      double dmax = 0;
      for (double v : dq) dmax = std::max(dmax, std::fabs(v));
      fmt::print(stderr, "newton {}: no lower point (clipped {}, largest |dq| {:.3g}){}\n",
                 res_.iterations, clipped, dmax, refresh ? ", a fresh tangent" : "");
    }
    return false;
  }
  if (debug_)
    fmt::print(stderr,
               "newton {}: alpha {:.3g}{} inf {:.3g} -> {:.3g}, two {:.3g} -> {:.3g}, touching "
               "contacts {} support {}\n",
               res_.iterations, alpha, clipped ? " (clipped)" : "", x.inf, next.inf, x.two, next.two,
               next.ev.active_contacts, next.ev.support_contacts);
  if (!fallback.empty() && alpha == 1.0 && next.two > kPoorContraction * x.two) {
    // A poor step: the fallback may be better (one evaluation more); the better of the two is
    // taken.
    Point alt;
    dq.swap(fallback);
    try_step(x, 1.0, dq, alt, false);
    if (alt.two < next.two) std::swap(next, alt), fell_back = true;
  }
  inv_.taken(x.q, next.q, alpha, x.two, next.two, fell_back);
  return true;
}

NewtonResult Newton::run(const std::function<double(const Evaluation&)>& reference_N,
                         std::vector<double>& q0) {
  Point x;
  // The iterate lives in x.q, and goes back into q0 however the solve ends.
  struct SwapBack {
    std::vector<double>& a;
    std::vector<double>& b;
    ~SwapBack() { a.swap(b); }
  } back{q0, x.q};
  x.q.swap(q0);
  if (opt_.remove_drift) drift_.project_displacement(x.q);
  evaluate(x.q, x.ev, true);
  norms(x.ev.load, x.inf, x.two);
  ground_stiffness(x.ev);
  {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::vector<double>> C;
    if (opt_.remove_drift) {
      C.resize(DriftModes::kModes);
      for (int k = 0; k < DriftModes::kModes; ++k) drift_.constraint(k, C[k]);
    }
    inv_.begin(C, [this](const std::vector<double>& a, const std::vector<double>& b) { return dot(a, b); });
    res_.seconds_assembly += seconds_since(t0);
  }
  std::vector<double> dq, fallback;
  Point next;
  for (;;) {
    const double ref = std::max(reference_N(x.ev), 1e-300);
    if (!std::isfinite(x.inf))
      throw NumericalError(fmt::format(
          "the static solve diverged: after {} Newton iterations the residual is not finite",
          res_.iterations));
    res_.residual_N = x.inf;
    res_.residual_rel = x.inf / ref;
    if (x.inf <= opt_.tolerance * ref) break;
    // (Every rank asks, and all stop if one was asked: a signal need not reach them all.)
    if (opt_.stop_requested && mpi_max(opt_.stop_requested() ? 1.0 : 0.0) > 0)
      throw Stopped(res_.iterations);
    if (res_.iterations >= opt_.max_iterations)
      throw NumericalError(fmt::format(
          "the static solve did not converge: after {} Newton iterations the largest residual "
          "force is {:.3g} N, {:.3g} of the support force {:.3g} N (tolerance {:.3g})",
          res_.iterations, x.inf, x.inf / ref, ref, opt_.tolerance));
    TangentStats ts;
    auto t0 = std::chrono::steady_clock::now();
    if (inv_.needs_tangent() && x.ev.pairs.empty()) evaluate(x.q, x.ev, true);  // a trial point's: none
    inv_.prepare(x.ev, ground_, ts);
    res_.seconds_assembly += seconds_since(t0);
    // Inexact Newton (a forcing term, as Eisenstat and Walker's): an iterative solve needs to be
    // only as accurate as the remaining distance to the tolerance, with a safety factor of 10,
    // and no more accurate than the Newton step itself can be, `forcing`; no looser than 1e-2,
    // no tighter than linear_rtol.
    const double rtol =
        std::clamp(std::max(opt_.forcing, 0.1 * opt_.tolerance * ref / x.inf), opt_.linear_rtol, 1e-2);
    t0 = std::chrono::steady_clock::now();
    inv_.solve(rhs(x.ev.load), rtol, dq, fallback, ts);
    hold_prescribed(dq);
    hold_prescribed(fallback);
    res_.seconds_linear += seconds_since(t0);
    res_.factorizations += ts.factorizations;
    res_.linear_iterations += ts.iterations;
    if (debug_)
      fmt::print(stderr, "newton {}: linear {} iterations{}, set-up {:.3f} s, solve {:.3f} s\n",
                 res_.iterations + 1, ts.iterations, ts.factorizations ? " (fresh)" : "",
                 ts.seconds_setup, ts.seconds_solve);
    ++res_.iterations;
    bool refresh = false, fell_back = false;
    if (!line_search(x, dq, fallback, next, refresh, fell_back)) {
      inv_.rejected(refresh, fell_back);
      continue;
    }
    std::swap(x, next);
  }
  std::vector<PairTangent>().swap(x.ev.pairs);  // (the last full step's, of no further use)
  res_.last = std::move(x.ev);
  return std::move(res_);
}

}  // namespace

NewtonResult equilibrate(const State& s, const System& sys, const Layout& layout,
                         TangentInverse& inverse, const NewtonOptions& opt,
                         const std::function<double(const Evaluation&)>& reference_N,
                         std::vector<double>& q) {
  Newton newton(s, sys, layout, inverse, opt);
  return newton.run(reference_N, q);
}

}  // namespace flexdem::quasi_static
