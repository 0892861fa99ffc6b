#include "tests_virtual/compression_static.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <fmt/format.h>

namespace flexdem::compression {

namespace {

namespace qs = quasi_static;

/// What each particle is to the test, by particle id: the grips and the gauge slabs (the lists of
/// `Layout` are storage indices of the whole state, which a distributed run's slabs renumber).
enum Role : std::uint8_t { kFree = 0, kLeft, kRight, kGaugeLeft, kGaugeRight };

class CompressionProtocol final : public qs::StaticProtocol {
 public:
  CompressionProtocol(const Spec& spec, const Layout& lay, const StaticSpec& ss, const State& s,
                      const std::function<void(const Record&)>& record)
      : spec_(spec), lay_(lay), record_(record), total_(static_increments(ss)) {
    u_max_ = 0.5 * spec.strain_max * lay.grip_length_m;
    h_ = (ss.fit_window[1] - ss.fit_window[0]) * u_max_ / ss.increments;
    const Particles& p = s.particles;
    std::size_t id_max = 0;
    for (const auto id : p.id) id_max = std::max(id_max, static_cast<std::size_t>(id));
    role_.assign(id_max + 1, kFree);
    auto mark = [&](const std::vector<std::uint32_t>& idx, Role r) {
      for (std::uint32_t a : idx) role_[static_cast<std::size_t>(p.id[a])] = r;
    };
    mark(lay.left, kLeft), mark(lay.right, kRight);
    mark(lay.gauge_left, kGaugeLeft), mark(lay.gauge_right, kGaugeRight);
  }

  double step_m() const { return h_; }
  double travel(int k) const { return std::min(k * h_, u_max_); }
  int increments() const override { return total_; }
  double level(int k) const override { return travel(k); }
  double predictor_ratio(int k) const override { return (travel(k) - travel(k - 1)) / h_; }

  // The grips' particles travel this increment's step along x, inwards in compression.
  void start(int, double from, double to, qs::StaticRun& run, std::vector<double>& q) override {
    const double du = to - from;
    const double inward = spec_.tension ? -1.0 : 1.0;  // the left grip moves +x in compression
    const Particles& p = run.working().particles;
    for (std::size_t a = 0; a < p.size(); ++a) {
      const Role r = role(p, a);
      if (r != kLeft && r != kRight) continue;
      double* qa = &q[6 * a];
      std::fill(qa, qa + 6, 0.0);
      qa[0] = (r == kLeft ? inward : -inward) * du;
    }
  }

  // The residual against the grips' force (the mean of the two), and never against less than
  // the force one bond of mean stiffness carries when an increment stretches it.
  double reference_N(const qs::Evaluation& ev, const qs::StaticRun& run) const override {
    const Particles& p = run.working().particles;
    const double fl = run.sum_owned([&](std::size_t a) { return role(p, a) == kLeft ? ev.load[6 * a] : 0.0; });
    const double fr = run.sum_owned([&](std::size_t a) { return role(p, a) == kRight ? ev.load[6 * a] : 0.0; });
    const qs::MeanPairStiffness& k = run.stiffness();
    return std::max(0.5 * std::fabs(fr - fl), k.pairs > 0 ? k.translational * h_ : 0.0);
  }

  double time_s(double u_m) const override { return u_m / spec_.v_load_m_s; }
  std::string where(double u_m) const override {
    return fmt::format("nominal strain {:.4g}", 2 * u_m / lay_.grip_length_m);
  }

  // The measures of compression.hpp (measure()), as sums over the particles each rank owns.
  void record(const qs::StaticPoint& pt, qs::StaticRun& run) override {
    const int k = pt.increment;
    const State& s = run.measured();
    const Particles& p = s.particles;
    auto sum_of = [&](Role r, auto&& value) {
      return run.sum_owned([&](std::size_t a) { return role(p, a) == r ? value(a) : 0.0; });
    };
    auto fx = [&](std::size_t a) { return p.fx[a]; };
    auto x = [&](std::size_t a) { return p.x[a]; };
    const double sign = spec_.tension ? -1.0 : 1.0;  // compression positive; tension positive
    Record r;
    r.step = k;
    r.time_s = time_s(travel(k));
    r.f_left_N = sum_of(kLeft, fx), r.f_right_N = sum_of(kRight, fx);
    r.stress_Pa = sign * 0.5 * (r.f_right_N - r.f_left_N) / lay_.area_m2;
    const double gl = sum_of(kGaugeLeft, x) / static_cast<double>(lay_.gauge_left.size()) - lay_.gauge_x0_left;
    const double gr = sum_of(kGaugeRight, x) / static_cast<double>(lay_.gauge_right.size()) - lay_.gauge_x0_right;
    r.strain_gauge = -sign * (gr - gl) / (lay_.gauge_x0_right - lay_.gauge_x0_left);
    r.strain_nominal = 2 * travel(k) / lay_.grip_length_m;
    r.kinetic_J = 0.0;
    r.elastic_J = run.whole().energy.bond_elastic + run.whole().energy.contact_elastic;
    if (run.writes()) record_(r);
  }

 private:
  Role role(const Particles& p, std::size_t a) const { return static_cast<Role>(role_[static_cast<std::size_t>(p.id[a])]); }

  const Spec& spec_;
  const Layout& lay_;
  const std::function<void(const Record&)>& record_;
  int total_;
  double u_max_ = 0, h_ = 0;        // each grip's travel at the end and per increment [m]
  std::vector<std::uint8_t> role_;  // [particle id] Role
};

}  // namespace

int static_increments(const StaticSpec& ss) {
  const double h = (ss.fit_window[1] - ss.fit_window[0]) / ss.increments;
  return static_cast<int>(std::ceil(1.0 / h - 1e-9));
}

qs::StaticStats run_static(const Spec& spec, const Layout& lay, const StaticSpec& ss,
                           const Model& m, State& s, const std::function<void(const Record&)>& record) {
  CompressionProtocol protocol(spec, lay, ss, s, record);
  double rmin = 1e300;
  for (double r : s.particles.radius) rmin = std::min(rmin, r);
  qs::StaticOptions opt = ss.solve;
  opt.remove_drift = false;  // the grips hold every rigid mode
  opt.contact_margin_m = std::max(10.0 * protocol.step_m(), 0.05 * rmin);
  opt.max_approach_m = 0;    // no supports to approach
  qs::StaticRun run(m, s, opt);
  return run.run(protocol);
}

}  // namespace flexdem::compression
