// Weibull statistics of strengths (ASTM C1239 procedure): the maximum-likelihood estimates solve
// the likelihood equation and recover the parameters of large samples; the unbiasing factor
// matches C1239's table; the 90 % bounds cover the true parameters in 90 % of repeated samples.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "analysis/weibull.hpp"

namespace flexdem {
namespace {

std::vector<double> weibull_sample(std::mt19937_64& rng, std::size_t n, double m, double s0) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> v(n);
  for (double& x : v) x = s0 * std::pow(-std::log(1.0 - u(rng)), 1.0 / m);
  return v;
}

TEST(Weibull, mle_solves_the_likelihood_equation_and_gives_sigma0_from_it) {
  const std::vector<double> s = {212e6, 245e6, 228e6, 260e6, 199e6, 237e6, 251e6, 221e6, 240e6,
                                 233e6};
  const WeibullFit f = weibull_mle(s);
  double s0 = 0, s1 = 0, ml = 0;
  for (double x : s) {
    const double p = std::pow(x, f.m);
    s0 += p, s1 += p * std::log(x), ml += std::log(x);
  }
  ml /= static_cast<double>(s.size());
  EXPECT_NEAR(s1 / s0 - 1 / f.m - ml, 0.0, 1e-12);
  EXPECT_NEAR(f.sigma0_Pa, std::pow(s0 / static_cast<double>(s.size()), 1 / f.m),
              1e-9 * f.sigma0_Pa);
  // Scaling every strength scales sigma_0 and leaves m alone.
  std::vector<double> t = s;
  for (double& x : t) x *= 3;
  const WeibullFit g = weibull_mle(t);
  EXPECT_NEAR(g.m, f.m, 1e-9 * f.m);
  EXPECT_NEAR(g.sigma0_Pa, 3 * f.sigma0_Pa, 1e-9 * g.sigma0_Pa);
}

TEST(Weibull, a_large_sample_recovers_m_and_sigma0) {
  std::mt19937_64 rng(42);
  const auto s = weibull_sample(rng, 20000, 8.0, 30e6);
  const WeibullFit f = weibull_mle(s);
  // Standard errors for N = 20000: m about 0.6 m / sqrt(N) ~ 0.4 %, sigma_0 ~ 1.1/(m sqrt N).
  EXPECT_NEAR(f.m / 8.0, 1.0, 0.02);
  EXPECT_NEAR(f.sigma0_Pa / 30e6, 1.0, 0.005);
}

TEST(Weibull, unbiasing_factor_matches_the_ASTM_C1239_table) {
  // C1239 Table: N = 10 -> 0.859, N = 20 -> 0.935, N = 30 -> 0.955 (Thoman et al. 1969).
  EXPECT_NEAR(weibull_pivots(10).unbiasing, 0.859, 0.006);
  EXPECT_NEAR(weibull_pivots(20).unbiasing, 0.935, 0.006);
  EXPECT_NEAR(weibull_pivots(30).unbiasing, 0.955, 0.006);
}

TEST(Weibull, ninety_percent_bounds_cover_the_true_parameters_in_ninety_percent_of_samples) {
  const std::size_t n = 10;
  const WeibullPivots pv = weibull_pivots(n, 0.9);
  std::mt19937_64 rng(7);
  const int trials = 2000;
  int cover_m = 0, cover_s = 0;
  for (int k = 0; k < trials; ++k) {
    const WeibullFit f = weibull_fit(weibull_sample(rng, n, 12.0, 50e6), pv);
    cover_m += f.m_lower <= 12.0 && 12.0 <= f.m_upper;
    cover_s += f.sigma0_lower_Pa <= 50e6 && 50e6 <= f.sigma0_upper_Pa;
    ASSERT_LT(f.m_lower, f.m);
    ASSERT_GT(f.m_upper, f.m);
  }
  // Binomial standard error sqrt(0.09/2000) = 0.67 %; allow four.
  EXPECT_NEAR(cover_m / double(trials), 0.9, 0.027);
  EXPECT_NEAR(cover_s / double(trials), 0.9, 0.027);
}

TEST(Weibull, bad_samples_are_refused) {
  EXPECT_THROW(weibull_mle({1.0}), std::invalid_argument);
  EXPECT_THROW(weibull_mle({1.0, -2.0}), std::invalid_argument);
  EXPECT_THROW(weibull_mle({3.0, 3.0, 3.0}), std::invalid_argument);
  EXPECT_THROW(weibull_pivots(10, 1.5), std::invalid_argument);
}

}  // namespace
}  // namespace flexdem
