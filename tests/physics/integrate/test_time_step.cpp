// Stable time step of bonded assemblies (spec §5 "Time step"). The exact critical step of
// velocity Verlet on the linearised bonded system is 2/omega_max, with omega_max^2 the largest
// eigenvalue of M^-1/2 K M^-1/2; K is assembled here from the parallel-bond springs of spec §3
// (kn A axial, kt A shear at the bond point, kt J twist, kn I_b bending, with the arms to the
// bond point), independently of the engine. Checks:
//  - estimate_time_step's critical step is never above the exact one, and within 3x of it, for
//    an equal and an unequal bonded pair, a simple-cubic lattice and a random polydisperse cluster;
//  - a randomly perturbed lattice run at the estimated dt (safety 0.5) keeps its energy within the
//    bound of an exactly integrated Verlet oscillator, and so does a run at 0.9 of the exact
//    critical step, while 1.1x and 3x the exact critical step blow up.
#include <gtest/gtest.h>
#include "core/parallel.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "analysis/energy.hpp"
#include "core/errors.hpp"
#include "integrate/time_step.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

constexpr double kKn = 1e15, kKt = kKn / 1.16, kRb = 11e-6, kRho = 3980.0;

/// Cross-product matrix: skew(n) v = n x v.
Eigen::Matrix3d skew(const Vec3& n) {
  Eigen::Matrix3d s;
  s << 0, -n.z, n.y, n.z, 0, -n.x, -n.y, n.x, 0;
  return s;
}

/// Exact critical step 2/omega_max of the linearised bonded system (contacts not included).
double exact_critical_step(const State& s) {
  const Particles& p = s.particles;
  const Bonds& b = s.bonds.parallel();
  const auto n = static_cast<Eigen::Index>(p.size());
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(6 * n, 6 * n);
  for (std::size_t q = 0; q < b.size(); ++q) {
    const std::uint32_t i = b.i[q], j = b.j[q];
    const Vec3 d = p.pos(j) - p.pos(i);
    const double dist = norm(d);
    const Vec3 nv = d / dist;
    const double gap = dist - p.radius[i] - p.radius[j];
    const double li = p.radius[i] + 0.5 * gap, lj = p.radius[j] + 0.5 * gap;
    const double A = std::numbers::pi * b.col[Bonds::Law::col_rb][q] * b.col[Bonds::Law::col_rb][q], Ib = A * b.col[Bonds::Law::col_rb][q] * b.col[Bonds::Law::col_rb][q] / 4;
    const double J = 2 * Ib;
    const Eigen::Vector3d nn(nv.x, nv.y, nv.z);
    const Eigen::Matrix3d P = nn * nn.transpose(), Q = Eigen::Matrix3d::Identity() - P;
    // Bond-point displacement du = u_j - u_i + n x (li th_i + lj th_j); rotation dth = th_j - th_i.
    Eigen::Matrix<double, 3, 12> Bu = Eigen::Matrix<double, 3, 12>::Zero();
    Eigen::Matrix<double, 3, 12> Bt = Eigen::Matrix<double, 3, 12>::Zero();
    const Eigen::Matrix3d S = skew(nv), I3 = Eigen::Matrix3d::Identity();
    Bu.block<3, 3>(0, 0) = -I3, Bu.block<3, 3>(0, 3) = li * S;
    Bu.block<3, 3>(0, 6) = I3, Bu.block<3, 3>(0, 9) = lj * S;
    Bt.block<3, 3>(0, 3) = -I3, Bt.block<3, 3>(0, 9) = I3;
    const Eigen::Matrix3d Du = b.col[Bonds::Law::col_kn][q] * A * P + b.col[Bonds::Law::col_kt][q] * A * Q;
    const Eigen::Matrix3d Dt = b.col[Bonds::Law::col_kt][q] * J * P + b.col[Bonds::Law::col_kn][q] * Ib * Q;
    const Eigen::Matrix<double, 12, 12> Kb = Bu.transpose() * Du * Bu + Bt.transpose() * Dt * Bt;
    const Eigen::Index dof[2] = {6 * static_cast<Eigen::Index>(i),
                                 6 * static_cast<Eigen::Index>(j)};
    for (int r = 0; r < 2; ++r)
      for (int c = 0; c < 2; ++c) K.block<6, 6>(dof[r], dof[c]) += Kb.block<6, 6>(6 * r, 6 * c);
  }
  Eigen::VectorXd inv_sqrt_m(6 * n);
  for (Eigen::Index a = 0; a < n; ++a) {
    const auto ua = static_cast<std::size_t>(a);
    for (int k = 0; k < 3; ++k) {
      inv_sqrt_m(6 * a + k) = std::sqrt(p.inv_mass[ua]);
      inv_sqrt_m(6 * a + 3 + k) = std::sqrt(p.inv_inertia[ua]);
    }
  }
  const Eigen::MatrixXd H = inv_sqrt_m.asDiagonal() * K * inv_sqrt_m.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H, Eigen::EigenvaluesOnly);
  return 2.0 / std::sqrt(es.eigenvalues().maxCoeff());
}

State bonded_pair(double ri, double rj, const Model& m) {
  State s;
  s.particles.add(1, {0, 0, 0}, ri, ri, kRho);
  s.particles.add(2, Vec3{1, 2, 2} / 3.0 * (ri + rj + 1e-6), rj, rj, kRho);
  testing::bond(m, s, 0, 1, kKn, kKt, kRb);
  return s;
}

State sc_lattice(int nside, const Model& m) {
  State s;
  const double r = 15e-6, l = 2 * r + 1e-6;
  auto idx = [&](int i, int j, int k) {
    return static_cast<std::uint32_t>((k * nside + j) * nside + i);
  };
  for (int k = 0; k < nside; ++k)
    for (int j = 0; j < nside; ++j)
      for (int i = 0; i < nside; ++i)
        s.particles.add(idx(i, j, k), {i * l, j * l, k * l}, r, r, kRho);
  for (int k = 0; k < nside; ++k)
    for (int j = 0; j < nside; ++j)
      for (int i = 0; i < nside; ++i) {
        if (i + 1 < nside) testing::bond(m, s, idx(i, j, k), idx(i + 1, j, k), kKn, kKt, kRb);
        if (j + 1 < nside) testing::bond(m, s, idx(i, j, k), idx(i, j + 1, k), kKn, kKt, kRb);
        if (k + 1 < nside) testing::bond(m, s, idx(i, j, k), idx(i, j, k + 1), kKn, kKt, kRb);
      }
  return s;
}

/// Random polydisperse cluster (radii 8-16 µm); every pair closer than 3 µm surface to surface is
/// bonded, so with a 2 µm skin no unbonded contact candidate exists.
State random_cluster(const Model& m) {
  State s;
  std::mt19937_64 rng(4242);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<Vec3> pos;
  std::vector<double> rad;
  while (pos.size() < 60) {
    const double r = 8e-6 + 8e-6 * u01(rng);
    const Vec3 c{90e-6 * u01(rng), 90e-6 * u01(rng), 90e-6 * u01(rng)};
    bool ok = true;
    for (std::size_t k = 0; k < pos.size() && ok; ++k) ok = norm(c - pos[k]) > r + rad[k] + 0.2e-6;
    if (ok) pos.push_back(c), rad.push_back(r);
  }
  for (std::size_t k = 0; k < pos.size(); ++k)
    s.particles.add(static_cast<std::int64_t>(100 + k), pos[k], rad[k], rad[k], kRho);
  for (std::uint32_t a = 0; a < pos.size(); ++a)
    for (std::uint32_t b = a + 1; b < pos.size(); ++b)
      if (norm(pos[b] - pos[a]) - rad[a] - rad[b] < 3e-6)
        testing::bond(m, s, a, b, kKn, kKt, 0.5 * std::min(rad[a], rad[b]));
  return s;
}

TEST(TimeStep, estimate_is_below_the_exact_critical_step_and_within_three_times_of_it) {
  Model m = testing::alumina_model(1e-12);
  struct Case {
    const char* name;
    State s;
  };
  std::vector<Case> cases;
  cases.push_back({"equal pair", bonded_pair(15e-6, 15e-6, m)});
  cases.push_back({"pair 10/20 um", bonded_pair(10e-6, 20e-6, m)});
  cases.push_back({"sc lattice 4^3", sc_lattice(4, m)});
  cases.push_back({"random cluster", random_cluster(m)});
  for (Case& c : cases) {
    ASSERT_GT(c.s.bonds.size(), 0u);
    Engine e(m, c.s);
    ASSERT_EQ(c.s.contacts.size(), 0u) << c.name;  // bonds only: the exact step covers it all
    const TimeStepEstimate est = estimate_time_step(m, c.s, 0.5, 1e-3);
    const double exact = exact_critical_step(c.s);
    EXPECT_LE(est.critical_s, exact) << c.name;
    EXPECT_GE(est.critical_s, exact / 3) << c.name;
    EXPECT_DOUBLE_EQ(est.dt_s, 0.5 * est.critical_s) << c.name;
    RecordProperty(std::string(c.name) + " estimate/exact", std::to_string(est.critical_s / exact));
  }
}

TEST(TimeStep, pair_estimate_is_below_the_spec_mode_steps_and_the_exact_step_is_the_coupled_one) {
  // Spec §5's modes for a bonded pair, both ends moving: axial 2/sqrt(kn A (1/m_i + 1/m_j)) and
  // rotational 2/sqrt(kt A (l_i^2/I_i + l_j^2/I_j)), l the arms to the bond point.
  Model m = testing::alumina_model(1e-12);
  for (const auto& [ri, rj] : {std::pair{15e-6, 15e-6}, std::pair{10e-6, 20e-6}}) {
    State s = bonded_pair(ri, rj, m);
    Engine e(m, s);
    const TimeStepEstimate est = estimate_time_step(m, s, 0.5, 1e-3);
    const double A = std::numbers::pi * kRb * kRb, gap = 1e-6;
    const double li = ri + gap / 2, lj = rj + gap / 2;
    const Particles& p = s.particles;
    const double axial = 2 / std::sqrt(kKn * A * (p.inv_mass[0] + p.inv_mass[1]));
    const double rot =
        2 / std::sqrt(kKt * A * (li * li * p.inv_inertia[0] + lj * lj * p.inv_inertia[1]));
    const double exact = exact_critical_step(s);
    EXPECT_LE(est.critical_s, std::min(axial, rot));
    // The fastest mode couples rotation with shear translation, so it is faster than the spec's
    // pure rotational mode: the spec's per-mode steps alone would not be safe.
    EXPECT_LT(exact, rot);
    EXPECT_LT(exact, axial);
    EXPECT_GE(est.critical_s, std::min(axial, rot) / 3);
    RecordProperty("exact_over_spec_rotational_r" + std::to_string(static_cast<int>(ri * 1e6)),
                   std::to_string(exact / rot));
  }
}

/// Runs a free 5^3 lattice with random velocities and spins at dt; returns max E(t)/E0 over the
/// run (sampled every step), or +inf if the engine stopped with a NumericalError.
double energy_growth(double dt, std::int64_t steps, double* exact_out = nullptr,
                     double* estimate_out = nullptr) {
  Model m = testing::alumina_model(1.0);
  State s = sc_lattice(5, m);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g01(0.0, 1.0);
  for (std::size_t a = 0; a < s.particles.size(); ++a) {
    s.particles.set_vel(a, Vec3{g01(rng), g01(rng), g01(rng)} * 1e-3);
    s.particles.set_omega(a, Vec3{g01(rng), g01(rng), g01(rng)} * (1e-3 / 15e-6));
  }
  Engine e(m, s);
  const double exact = exact_critical_step(s);
  const TimeStepEstimate est = estimate_time_step(m, s, 0.5, 1e-3);
  if (exact_out) *exact_out = exact;
  if (estimate_out) *estimate_out = est.dt_s;
  if (dt <= 0) return 0;  // query only
  m.dt_s = dt;            // the engine reads the model by reference
  update_energy(m, s);
  const double E0 = s.energy.total();
  double worst = 1;
  try {
    e.run(steps, [&](const State&) {
      update_energy(m, s);
      worst = std::max(worst, s.energy.total() / E0);
    });
  } catch (const NumericalError&) {
    return std::numeric_limits<double>::infinity();
  }
  return std::isfinite(worst) ? worst : std::numeric_limits<double>::infinity();
}

TEST(TimeStep, perturbed_lattice_is_stable_at_the_estimate_and_blows_up_above_the_exact_limit) {
  // 125 particles: one thread avoids barrier cost; restored afterwards.
  const int saved = parallel::threads();
  parallel::set_threads(1);
  double exact = 0, estimate = 0;
  energy_growth(0, 0, &exact, &estimate);
  // A Verlet-integrated oscillator at omega dt keeps p^2 + omega^2 (1 - omega^2 dt^2/4) q^2, so its
  // true energy stays within 1/(1 - (omega dt / 2)^2) of the start: the bound at omega_max.
  auto bound = [&](double dt) {
    const double h = dt / exact;  // omega_max dt / 2
    return 1.0 / (1.0 - h * h);
  };
  const double at_estimate = energy_growth(estimate, 3000);
  const double at_09 = energy_growth(0.9 * exact, 3000);
  const double at_11 = energy_growth(1.1 * exact, 3000);
  const double at_3 = energy_growth(3.0 * exact, 3000);
  parallel::set_threads(saved);
  EXPECT_LE(at_estimate, bound(estimate) * (1 + 1e-3));
  EXPECT_LE(at_09, bound(0.9 * exact) * (1 + 1e-3));
  EXPECT_GT(at_11, 1e6);
  EXPECT_GT(at_3, 1e6);
  RecordProperty("max_E_over_E0_at_estimate", std::to_string(at_estimate));
  RecordProperty("max_E_over_E0_at_0.9_exact", std::to_string(at_09));
}

}  // namespace
}  // namespace flexdem
