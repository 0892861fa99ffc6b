// Bond strengths (spec §8): the per-bond draws follow their distributions and depend only on the
// seed and the bond's particle ids (the [strength] keys: tests/unit/app/test_strength_config.cpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "scene/bond_strength.hpp"

namespace flexdem {
namespace {

using L = Bonds::Law;
using D = StrengthSpec::Distribution;

Bonds many_bonds(std::size_t n) {
  Bonds b;
  for (std::size_t k = 0; k < n; ++k)
    b.add(static_cast<std::int64_t>(2 * k), static_cast<std::int64_t>(2 * k + 1), 0, 1, 1e15,
          8e14, 11e-6, 0, 1, 0, 0);
  return b;
}

struct Stats {
  double mean = 0, sd = 0;
};
Stats stats(const avec<double>& v) {
  Stats s;
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  for (double x : v) s.sd += (x - s.mean) * (x - s.mean);
  s.sd = std::sqrt(s.sd / static_cast<double>(v.size() - 1));
  return s;
}

TEST(BondStrength, new_bonds_never_break_and_none_keeps_it_so) {
  Bonds b = many_bonds(3);
  EXPECT_EQ(b.col[L::col_sigma_c][1], INFINITY);
  StrengthSpec s;
  s.distribution = D::constant, s.sigma_c_Pa = 3e7, s.tau_c_Pa = 2e7;
  assign_strengths(s, 1, b);
  EXPECT_EQ(b.col[L::col_sigma_c][2], 3e7);
  EXPECT_EQ(b.col[L::col_tau_c][2], 2e7);
  StrengthSpec file;
  file.distribution = D::file;
  assign_strengths(file, 1, b);  // keeps what the bonds hold
  EXPECT_EQ(b.col[L::col_sigma_c][2], 3e7);
  assign_strengths(StrengthSpec{}, 1, b);
  EXPECT_EQ(b.col[L::col_sigma_c][2], INFINITY);
  EXPECT_EQ(b.col[L::col_tau_c][0], INFINITY);
}

TEST(BondStrength, normal_draws_have_the_mean_and_spread_asked_for_and_are_positive) {
  const std::size_t n = 40000;
  Bonds b = many_bonds(n);
  StrengthSpec s;
  s.distribution = D::normal, s.sigma_c_Pa = 30e6, s.tau_c_Pa = 20e6, s.cv = 0.1;
  assign_strengths(s, 7, b);
  const Stats sg = stats(b.col[L::col_sigma_c]), ta = stats(b.col[L::col_tau_c]);
  // Mean within 4 standard errors; the sample sd within 3 % (its standard error is ~0.4 %).
  EXPECT_NEAR(sg.mean, 30e6, 4 * 3e6 / std::sqrt(double(n)));
  EXPECT_NEAR(ta.mean, 20e6, 4 * 2e6 / std::sqrt(double(n)));
  EXPECT_NEAR(sg.sd / 3e6, 1.0, 0.03);
  EXPECT_NEAR(ta.sd / 2e6, 1.0, 0.03);
  // sigma_c and tau_c are independent draws: their correlation is within noise of zero.
  double cov = 0;
  for (std::size_t k = 0; k < n; ++k)
    cov += (b.col[L::col_sigma_c][k] - sg.mean) * (b.col[L::col_tau_c][k] - ta.mean);
  EXPECT_LT(std::fabs(cov / (n - 1) / (sg.sd * ta.sd)), 4 / std::sqrt(double(n)));
  // A spread so wide that a third of the plain normal lies below zero: truncation keeps every
  // strength positive, and the truncated mean lies above the untruncated one.
  s.cv = 2.0;
  assign_strengths(s, 7, b);
  EXPECT_GT(*std::min_element(b.col[L::col_sigma_c].begin(), b.col[L::col_sigma_c].end()), 0.0);
  EXPECT_GT(stats(b.col[L::col_sigma_c]).mean, 1.3 * 30e6);
}

TEST(BondStrength, weibull_draws_follow_one_minus_exp_of_minus_s_over_sigma0_to_the_m) {
  const std::size_t n = 40000;
  Bonds b = many_bonds(n);
  StrengthSpec s;
  s.distribution = D::weibull, s.sigma_c_Pa = 30e6, s.tau_c_Pa = 25e6, s.weibull_m = 8;
  assign_strengths(s, 3, b);
  std::vector<double> v(b.col[L::col_sigma_c].begin(), b.col[L::col_sigma_c].end());
  std::sort(v.begin(), v.end());
  // Kolmogorov–Smirnov distance to the Weibull distribution function; 1.63/sqrt(n) is the 1 %
  // critical value.
  double ks = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double F = 1 - std::exp(-std::pow(v[k] / 30e6, 8.0));
    ks = std::max({ks, std::fabs(F - double(k) / n), std::fabs(F - double(k + 1) / n)});
  }
  EXPECT_LT(ks, 1.63 / std::sqrt(double(n)));
  // The median of the shear strengths is tau_0 (ln 2)^(1/m).
  std::vector<double> t(b.col[L::col_tau_c].begin(), b.col[L::col_tau_c].end());
  std::nth_element(t.begin(), t.begin() + n / 2, t.end());
  EXPECT_NEAR(t[n / 2] / (25e6 * std::pow(std::log(2.0), 1.0 / 8)), 1.0, 0.01);
}

TEST(BondStrength, draws_depend_on_the_seed_and_the_particle_ids_only) {
  const std::size_t n = 500;
  Bonds a = many_bonds(n);
  StrengthSpec s;
  s.distribution = D::normal, s.sigma_c_Pa = 30e6, s.tau_c_Pa = 30e6, s.cv = 0.1;
  assign_strengths(s, 11, a);
  // The same bonds in another order, plus bonds the first table lacks: each bond (by its ids)
  // gets the same strength bit for bit.
  Bonds c = many_bonds(n + 100);
  std::vector<std::size_t> order(c.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::shuffle(order.begin(), order.end(), std::mt19937_64(5));
  Bonds shuffled;
  for (std::size_t k : order)
    shuffled.add(c.id_i[k], c.id_j[k], 0, 1, 1e15, 8e14, 11e-6, 0, 1, 0, 0);
  assign_strengths(s, 11, shuffled);
  for (std::size_t k = 0; k < shuffled.size(); ++k) {
    const auto pair = shuffled.id_i[k] / 2;
    if (pair >= static_cast<std::int64_t>(n)) continue;
    EXPECT_EQ(shuffled.col[L::col_sigma_c][k], a.col[L::col_sigma_c][pair]);
    EXPECT_EQ(shuffled.col[L::col_tau_c][k], a.col[L::col_tau_c][pair]);
  }
  // Another seed, other strengths.
  Bonds d = many_bonds(n);
  assign_strengths(s, 12, d);
  std::size_t same = 0;
  for (std::size_t k = 0; k < n; ++k) same += d.col[L::col_sigma_c][k] == a.col[L::col_sigma_c][k];
  EXPECT_EQ(same, 0u);
  // The uniform numbers lie strictly inside (0, 1).
  for (std::uint32_t k = 0; k < 1000; ++k) {
    const double u = strength_uniform(0, 0, 0, 0, k);
    EXPECT_GT(u, 0.0);
    EXPECT_LT(u, 1.0);
  }
}

}  // namespace
}  // namespace flexdem
