// The multisecant correction of a kept factor (quasi_static/secant_memory.hpp) on a linear
// system K q = b whose "factor" H0 is the exact inverse of a matrix that misses K by a term of
// rank k: the corrected iteration q <- q + H r learns the missing term from its own steps and
// converges in about k + 1 iterations (as a Krylov method would), where the plain iteration
// q <- q + H0 r contracts only at the spectral radius of I - H0 K per step.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <random>
#include <vector>

#include "quasi_static/secant_memory.hpp"

namespace flexdem::quasi_static {
namespace {

struct LinearCase {
  Eigen::MatrixXd K, H0;
  Eigen::VectorXd b;
};

/// K = A A^T + n I (SPD, n x n); the factor's matrix P = K - V V^T misses K by rank k, with V
/// scaled so that P stays definite and I - H0 K has a spectral radius of about 0.5.
LinearCase make_case(int n, int k, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd A(n, n), V(n, k);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) A(r, c) = g(rng);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < k; ++c) V(r, c) = g(rng);
  LinearCase lc;
  lc.K = A * A.transpose() + n * Eigen::MatrixXd::Identity(n, n);
  // P = K - a V V^T with a chosen so that P's smallest eigenvalue is half K's: then H0 K has
  // eigenvalues between 1 and about 2 along V, and the plain iteration contracts by about 0.5.
  const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(lc.K).eigenvalues()(0);
  const double vmax = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(V * V.transpose()).eigenvalues()(n - 1);
  const Eigen::MatrixXd P = lc.K - 0.5 * lmin / vmax * V * V.transpose();
  lc.H0 = P.inverse();
  lc.b.resize(n);
  for (int r = 0; r < n; ++r) lc.b(r) = g(rng);
  return lc;
}

std::vector<double> to_std(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

/// Iterations of q <- q + H r (r = b - K q) until |r| <= tol |b|; the secant memory corrects
/// H0 r when given.
int iterate(const LinearCase& lc, SecantMemory* mem, double tol, int max_it, double* residual) {
  const Eigen::Index n = lc.b.size();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(n);
  const SecantMemory::Dot dot = [](const std::vector<double>& a, const std::vector<double>& b) {
    double t = 0;
    for (std::size_t i = 0; i < a.size(); ++i) t += a[i] * b[i];
    return t;
  };
  int it = 0;
  for (; it < max_it; ++it) {
    const Eigen::VectorXd r = lc.b - lc.K * q;
    *residual = r.norm() / lc.b.norm();
    if (*residual <= tol) break;
    std::vector<double> dq = to_std(lc.H0 * r);
    if (mem) mem->correct(to_std(r), dq, dot);
    const Eigen::VectorXd s = Eigen::Map<Eigen::VectorXd>(dq.data(), n);
    q += s;
    if (mem) mem->accepted(dq);
  }
  return it;
}

TEST(SecantMemory, corrected_steps_converge_in_about_rank_plus_one_iterations_on_a_rank_k_miss) {
  constexpr int kN = 40, kRank = 3;
  const LinearCase lc = make_case(kN, kRank, 7);
  double res_plain = 0, res_sec = 0;
  const int plain = iterate(lc, nullptr, 1e-10, 200, &res_plain);
  SecantMemory mem(kRank + 1);
  const int sec = iterate(lc, &mem, 1e-10, 200, &res_sec);
  EXPECT_LE(res_sec, 1e-10);
  EXPECT_LE(res_plain, 1e-10);
  // In exact arithmetic k + 2 residuals (k + 1 corrected steps) suffice; rounding may cost one.
  EXPECT_LE(sec, kRank + 3) << "plain iteration took " << plain;
  // The plain iteration at a rate of about 0.5: some 30 iterations to 1e-10.
  EXPECT_GE(plain, 3 * sec);
}

TEST(SecantMemory, too_shallow_a_memory_still_converges_and_beats_the_plain_iteration) {
  // Depth 1 < rank: each correction uses the last step only (a Broyden-type secant method).
  const LinearCase lc = make_case(40, 3, 11);
  double r0 = 0, r1 = 0;
  const int plain = iterate(lc, nullptr, 1e-10, 300, &r0);
  SecantMemory mem(1);
  const int sec = iterate(lc, &mem, 1e-10, 300, &r1);
  EXPECT_LE(r1, 1e-10);
  EXPECT_LT(sec, plain);
}

TEST(SecantMemory, depth_zero_and_a_cleared_memory_leave_the_factor_step_unchanged) {
  const SecantMemory::Dot dot = [](const std::vector<double>& a, const std::vector<double>& b) {
    double t = 0;
    for (std::size_t i = 0; i < a.size(); ++i) t += a[i] * b[i];
    return t;
  };
  std::vector<double> r1{1, 2, 3}, r2{0.5, 1, 1}, dq{0.1, 0.2, 0.3};
  SecantMemory none(0);
  EXPECT_FALSE(none.correct(r1, dq, dot));
  EXPECT_EQ(dq, (std::vector<double>{0.1, 0.2, 0.3}));

  SecantMemory mem(4);
  EXPECT_FALSE(mem.correct(r1, dq, dot));  // no pair yet
  mem.accepted(dq);
  std::vector<double> dq2{0.05, 0.1, 0.1};
  EXPECT_TRUE(mem.correct(r2, dq2, dot));  // the first pair
  EXPECT_EQ(mem.pairs(), 1u);
  mem.clear();
  std::vector<double> dq3{0.05, 0.1, 0.1};
  EXPECT_FALSE(mem.correct(r2, dq3, dot));
  EXPECT_EQ(dq3, (std::vector<double>{0.05, 0.1, 0.1}));
  // A new system: the last point is forgotten, so no pair joins residuals of two systems.
  mem.accepted(dq3);
  mem.forget_point();
  std::vector<double> dq4{0.01, 0.0, 0.0};
  EXPECT_FALSE(mem.correct(r1, dq4, dot));
  EXPECT_EQ(mem.pairs(), 0u);
}

}  // namespace
}  // namespace flexdem::quasi_static
