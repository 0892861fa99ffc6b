// Bond failure in quasi-static equilibrium (quasi_static/static_run.hpp, docs/static-fracture.md):
// a single bond, pulled apart or sheared by a prescribed displacement, breaks exactly at the
// level where the law's rim stress reaches its strength, found by the event search to 1e-9 of
// the load factor; the broken pair then carries nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "quasi_static/static_run.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

namespace qs = quasi_static;
using L = Bonds::Law;

constexpr double kR = 15e-6, kGap = 1e-6, kD0 = 2 * kR + kGap;  // centre distance [m]
constexpr double kKn = 1e15, kKt = 1e15 / 1.16, kRb = 11e-6;
constexpr double kInf = INFINITY;

/// Particle 2 is moved by the level along `axis` from particle 1, both prescribed.
class PullProtocol final : public qs::StaticProtocol {
 public:
  PullProtocol(int axis, double level_max, int increments)
      : axis_(axis), max_(level_max), n_(increments) {}
  int increments() const override { return n_; }
  double level(int k) const override { return max_ * k / n_; }
  double predictor_ratio(int) const override { return 1.0; }
  void start(int, double from, double to, qs::StaticRun& run, std::vector<double>& q) override {
    std::fill(q.begin(), q.end(), 0.0);
    const Particles& p = run.working().particles;
    for (std::size_t a = 0; a < p.size(); ++a)
      if (p.id[a] == 2) q[6 * a + static_cast<std::size_t>(axis_)] = to - from;
  }
  double reference_N(const qs::Evaluation&, const qs::StaticRun&) const override { return 1.0; }
  double time_s(double level) const override { return level; }
  std::string where(double level) const override { return fmt::format("u = {:g} m", level); }
  void record(const qs::StaticPoint& pt, qs::StaticRun& run) override {
    points.push_back(pt);
    tension.push_back(run.whole().bonds.parallel().col[L::col_tension][0]);
  }
  bool breaks_bonds() const override { return true; }
  void broke(const std::vector<qs::StaticBreak>& b, qs::StaticRun&) override {
    breaks.insert(breaks.end(), b.begin(), b.end());
  }

  std::vector<qs::StaticPoint> points;
  std::vector<double> tension;
  std::vector<qs::StaticBreak> breaks;

 private:
  int axis_;
  double max_;
  int n_;
};

struct PairRun {
  std::vector<qs::StaticBreak> breaks;
  std::vector<qs::StaticPoint> points;
  std::vector<double> tension;
  bool intact = true;
};

PairRun pull(int axis, double sigma_c, double tau_c, double level_max, int increments) {
  Model m = testing::alumina_model(0.0);
  State s;
  s.particles.add(1, {0, 0, 0}, kR, kR, 3980);
  s.particles.add(2, {kD0, 0, 0}, kR, kR, 3980);
  for (auto& mo : s.particles.motion) mo = Motion::prescribed;
  testing::bond(m, s, 0, 1, kKn, kKt, kRb);
  s.bonds.parallel().col[L::col_sigma_c][0] = sigma_c;
  s.bonds.parallel().col[L::col_tau_c][0] = tau_c;
  PullProtocol protocol(axis, level_max, increments);
  qs::StaticOptions opt;
  opt.remove_drift = false;
  opt.linear_solver = "cholesky";
  opt.break_tolerance = 1e-12;
  qs::StaticRun run(m, s, opt);
  run.run(protocol);
  return {protocol.breaks, protocol.points, protocol.tension, s.bonds.parallel().intact[0] != 0};
}

TEST(StaticFracturePair, pulled_apart_the_bond_breaks_where_T_over_A_reaches_sigma_c) {
  const double sigma_c = 20e6;
  // The increment of the one step, T = kn A u (laws/parallel_bond.hpp step 3): u* = sigma_c/kn.
  const double u_star = sigma_c / kKn;
  const PairRun r = pull(0, sigma_c, kInf, 3.0 * u_star, 4);
  ASSERT_EQ(r.breaks.size(), 1u);
  const qs::StaticBreak& b = r.breaks[0];
  EXPECT_NEAR(b.at.level / u_star, 1.0, 1e-9);
  EXPECT_EQ(b.bond.mode, laws::BondFailure::tension);
  EXPECT_NEAR(b.bond.sigma_max_Pa / sigma_c, 1.0, 1e-9);
  EXPECT_EQ(b.at.event, 1);
  EXPECT_FALSE(r.intact);
  // After the break the pair carries nothing; the test goes on to the last increment.
  EXPECT_EQ(r.points.back().kind, qs::StaticPoint::at_increment);
  EXPECT_EQ(r.points.back().level, 3.0 * u_star);
  // Before: the increment below the break, then the break's own equilibrium.
  ASSERT_GE(r.points.size(), 4u);
  EXPECT_EQ(r.points[1].kind, qs::StaticPoint::at_increment);
  EXPECT_EQ(r.points[2].kind, qs::StaticPoint::at_break);
  EXPECT_NEAR(r.tension[2] / (sigma_c * std::numbers::pi * kRb * kRb), 1.0, 1e-9);
}

TEST(StaticFracturePair, sheared_the_bond_breaks_where_Fs_over_A_reaches_tau_c) {
  const double tau_c = 20e6;
  // One step of the law from the unloaded bond: the shear increment is the part of the
  // displacement u (along y) normal to the new normal, |Fs| = kt A u d0 / sqrt(d0^2 + u^2), so
  // tau = tau_c at u* = tau_c d0 / sqrt(kt^2 d0^2 - tau_c^2).
  const double u_star = tau_c * kD0 / std::sqrt(kKt * kKt * kD0 * kD0 - tau_c * tau_c);
  const PairRun r = pull(1, kInf, tau_c, 2.5 * u_star, 1);
  ASSERT_EQ(r.breaks.size(), 1u);
  const qs::StaticBreak& b = r.breaks[0];
  EXPECT_NEAR(b.at.level / u_star, 1.0, 1e-9);
  EXPECT_EQ(b.bond.mode, laws::BondFailure::shear);
  EXPECT_NEAR(b.bond.tau_max_Pa / tau_c, 1.0, 1e-9);
  EXPECT_FALSE(r.intact);
}

TEST(StaticFracturePair, a_bond_below_its_strength_survives_the_test) {
  const double sigma_c = 20e6;
  const PairRun r = pull(0, sigma_c, kInf, 0.9 * sigma_c / kKn, 3);
  EXPECT_TRUE(r.breaks.empty());
  EXPECT_TRUE(r.intact);
  EXPECT_EQ(r.points.size(), 4u);
}

}  // namespace
}  // namespace flexdem
