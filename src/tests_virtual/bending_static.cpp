#include "tests_virtual/bending_static.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "quasi_static/petsc_env.hpp"

namespace flexdem::bending {

namespace {

namespace qs = quasi_static;

constexpr std::size_t kFirstUpper = 2;  // add_supports: lower left, lower right, then the upper

/// The bending test as a static protocol: the upper support(s) move down by h per increment.
class BendingProtocol final : public qs::StaticProtocol {
 public:
  BendingProtocol(const Spec& spec, const StaticSpec& ss, Progress& pr,
                  const std::function<void(const Record&)>& record)
      : spec_(spec), ss_(ss), pr_(pr), record_(record), total_(static_increments(ss)),
        h_((ss.fit_window[1] - ss.fit_window[0]) * spec.dz_max_m / ss.increments) {}

  double step_m() const { return h_; }
  int increments() const override { return total_; }
  double dz(int k) const { return std::min(k * h_, spec_.dz_max_m); }
  double level(int k) const override { return dz(k); }

  void move(double dz_m, qs::StaticRun& run) override {
    std::vector<BodyState>& b = run.working().bodies;
    for (std::size_t i = kFirstUpper; i < b.size(); ++i) b[i].position.z = pr_.z0[i] - dz_m;
  }
  double predictor_ratio(int k) const override { return (dz(k) - dz(k - 1)) / h_; }

  // The first loading increment starts from the beam moved down rigidly until the lower
  // supports carry what the upper one pushes (net vertical force zero): the beam touches them
  // only at increment 0's zero overlap, and without that start Newton's first steps meet no
  // stiffness against a rigid turn about y and stride by radians (docs/static-solver.md). The
  // net force is monotone in the shift, from downwards at 0 (the lower contacts open) to
  // upwards at -h (the upper one relieved): regula falsi (Illinois) between the two. Only for a
  // solve from the specimen as given without a predictor (with bond failure, the search for a
  // break's level inside the first increment starts from the increment's own solution).
  void start(int k, double from, double to, qs::StaticRun& run, std::vector<double>& q) override {
    if (k != 1 || from != dz(0) || !(to > from)) return;
    if (std::any_of(q.begin(), q.end(), [](double v) { return v != 0; })) return;
    const std::size_t nw = q.size() / 6;
    auto net_fz = [&](double dz_shift) {
      for (std::size_t a = 0; a < nw; ++a) q[6 * a + 2] = dz_shift;
      return run.net_load(q, 2);
    };
    const double h = h_;
    double a = 0, fa = net_fz(0), b = -h, fb = net_fz(-h), x = 0;
    if (!(fa < 0 && fb > 0)) {  // not bracketed (a beam pressed at no support): no shift
      for (std::size_t c = 0; c < nw; ++c) q[6 * c + 2] = 0;
      return;
    }
    int side = 0;
    for (int it = 0; it < 40 && std::fabs(b - a) > 1e-6 * h; ++it) {
      x = (a * fb - b * fa) / (fb - fa);
      const double fx = net_fz(x);
      if (fx == 0) break;
      if ((fx < 0) == (fa < 0)) {
        a = x, fa = fx;
        if (side == -1) fb *= 0.5;
        side = -1;
      } else {
        b = x, fb = fx;
        if (side == 1) fa *= 0.5;
        side = 1;
      }
      if (std::fabs(fx) < 1e-3 * std::max(std::fabs(fa), std::fabs(fb))) break;
    }
    for (std::size_t c = 0; c < nw; ++c) q[6 * c + 2] = x;
  }

  // Increment 0 is the specimen as given (dz = 0, the supports touching at zero overlap), not
  // solved: the small imbalance a generated packing keeps (5e-4 of the first increment's
  // support force on the reference specimen) is taken in by increment 1's Newton solve. Solving
  // it apart needs a factor of its own, of a beam that barely touches its supports, and that
  // factor is of no use afterwards (docs/static-solver.md).
  bool solved(int k) const override { return k > 0; }

  // The residual is measured against the force the supports carry (the mean of the lower and
  // upper totals), and never against less than the force one bond of mean stiffness carries
  // when an increment stretches it (the specimen's own equilibrium at dz = 0, before any
  // support force).
  double reference_N(const qs::Evaluation& ev, const qs::StaticRun& run) const override {
    double f = 0;
    for (const Vec3& b : ev.body_force) f += std::fabs(b.z);
    const qs::MeanPairStiffness& k = run.stiffness();
    const double f_scale = k.pairs > 0 ? k.translational * h_ : 0.0;
    return std::max(0.5 * f, f_scale);
  }

  double time_s(double dz_m) const override { return dz_m / spec_.v_load_m_s; }
  std::string where(double dz_m) const override { return fmt::format("dz = {:.4g} um", dz_m * 1e6); }
  bool wants_state(double dz_m) const override { return ss_.wants_state && ss_.wants_state(dz_m); }

  void record(const qs::StaticPoint& pt, qs::StaticRun& run) override {
    pr_.load_steps = pt.increment;
    if (!run.writes()) return;
    const State& s = run.whole();
    Record r;
    r.step = pt.increment;
    r.point = &pt;
    r.time_s = s.time_s;
    r.dz_m = upper_dz_m(pr_, s);
    r.f_upper_N = upper_force_N(s);
    for (const BodyState& b : s.bodies) r.support_fz_N.push_back(b.force.z);
    r.kinetic_J = 0.0;
    r.elastic_J = s.energy.bond_elastic + s.energy.contact_elastic;
    record_(r);
  }

  // ---- bond failure ----
  bool breaks_bonds() const override { return ss_.failure; }
  double force_N(const qs::StaticRun& run) const override { return upper_force_N(run.whole()); }
  void broke(const std::vector<qs::StaticBreak>& breaks, qs::StaticRun& run) override {
    if (run.writes() && ss_.on_breaks) ss_.on_breaks(breaks);
  }
  // Rank 0 decides (only it records), every rank hears it. On a snap-back branch the estimate
  // of the force at the furthest position is only that: the end is confirmed by the force
  // solved there (the probe is collective, so every rank takes it).
  bool finished(const qs::StaticPoint& pt, qs::StaticRun& run) override {
    const bool end = run.writes() && ss_.finished && ss_.finished();
    bool over = qs::mpi_max(end ? 1.0 : 0.0) > 0;
    if (over && pt.branch == qs::StaticPoint::snap_back && ss_.confirm_end) {
      const std::vector<Vec3> f = run.body_forces_at(pt.highest_level);
      double upper = 0;
      for (std::size_t k = kFirstUpper; k < f.size(); ++k) upper += f[k].z;
      const bool confirmed = run.writes() && ss_.confirm_end(upper);
      over = qs::mpi_max(confirmed ? 1.0 : 0.0) > 0;
    }
    return over;
  }
  bool safe_point(const qs::BreakingProgress& progress, qs::StaticRun& run) override {
    if (!ss_.safe_point) return false;
    const int mine = run.writes() ? ss_.safe_point(progress.stats.equilibria) : 0;
    const int act = static_cast<int>(qs::mpi_max(static_cast<double>(mine)));
    if (act == 0) return false;
    run.with_whole([&] {
      if (run.writes() && ss_.write_checkpoint) ss_.write_checkpoint(progress);
    });
    return act == 2;
  }

 private:
  const Spec& spec_;
  const StaticSpec& ss_;
  Progress& pr_;
  const std::function<void(const Record&)>& record_;
  int total_;
  double h_;  // the upper support's travel per increment [m]
};

}  // namespace

int static_increments(const StaticSpec& ss) {
  const double h = (ss.fit_window[1] - ss.fit_window[0]) / ss.increments;
  return static_cast<int>(std::ceil(1.0 / h - 1e-9));
}

StaticStats run_static(const Spec& spec, const StaticSpec& ss, const Model& m, State& s,
                       Progress& pr, const std::function<void(const Record&)>& record) {
  const std::size_t nb = s.bodies.size();
  if (!ss.resume) {  // (a resumed run's supports, z0 and phase are its checkpoint's)
    // Supports touching the beam: add_supports left them approach_gap away.
    for (std::size_t k = 0; k < nb; ++k) {
      const double side = k < kFirstUpper ? -1.0 : 1.0;
      s.bodies[k].position.z -= side * spec.approach_gap_m;
      s.bodies[k].velocity = Vec3{};
    }
    pr.z0.resize(nb);
    for (std::size_t k = 0; k < nb; ++k) pr.z0[k] = s.bodies[k].position.z;
    pr.phase = Progress::loading;
    pr.approach_steps = 0;
  }

  BendingProtocol protocol(spec, ss, pr, record);
  const double h = protocol.step_m();
  double rmin = 1e300;
  for (double r : s.particles.radius) rmin = std::min(rmin, r);
  qs::StaticOptions opt = ss.solve;
  opt.remove_drift = spec.remove_drift;
  opt.contact_margin_m = std::max(10.0 * h, 0.05 * rmin);
  opt.max_approach_m = h;
  qs::StaticRun run(m, s, opt);
  const StaticStats st = run.run(protocol, ss.resume);
  pr.phase = Progress::done;
  return st;
}

}  // namespace flexdem::bending
