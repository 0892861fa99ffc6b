#pragma once
// Two-parameter Weibull statistics of strengths by maximum likelihood, as ASTM C1239 does it:
//   P(strength <= s) = 1 - exp(-(s / sigma_0)^m).
//
// Estimates. The likelihood equation for m,
//   sum s_i^m ln s_i / sum s_i^m - 1/m - (1/N) sum ln s_i = 0,
// has one root; the characteristic strength follows as sigma_0 = ((1/N) sum s_i^m)^(1/m).
//
// Bias and confidence bounds. m_hat/m and m_hat ln(sigma_0_hat / sigma_0) are pivotal: their
// distributions depend on N only (Thoman, Bain & Antle, Technometrics 11 (1969) 445–460), which
// is where C1239's tables of the unbiasing factor and of the bound factors come from. They are
// computed here the same way, by Monte Carlo on samples of size N from the unit Weibull
// distribution (fixed seed, `kWeibullPivotSamples` samples), so any N is covered:
//   m_unbiased = m_hat * b,  b = 1 / mean(m_hat/m);
//   m      in [m_hat / q_(1+c)/2 , m_hat / q_(1-c)/2 ]        q = quantiles of m_hat/m;
//   sigma_0 in [sigma_0_hat exp(-t_(1+c)/2 / m_hat), sigma_0_hat exp(-t_(1-c)/2 / m_hat)]
//                                                               t = quantiles of m_hat ln(.)
// with confidence c (0.9 for the 90 % bounds C1239 reports).
#include <cstdint>
#include <vector>

namespace flexdem {

inline constexpr int kWeibullPivotSamples = 20000;

struct WeibullFit {
  std::size_t n = 0;
  double m = 0;                  // maximum-likelihood modulus (biased high for small N)
  double m_unbiased = 0;         // m times the unbiasing factor
  double m_lower = 0, m_upper = 0;            // confidence bounds of m
  double sigma0_Pa = 0;                       // maximum-likelihood characteristic strength
  double sigma0_lower_Pa = 0, sigma0_upper_Pa = 0;  // its confidence bounds
  double confidence = 0;         // of the bounds, e.g. 0.9
};

/// The maximum-likelihood modulus and characteristic strength of `strengths` (all > 0, at least
/// two different values); throws std::invalid_argument otherwise.
WeibullFit weibull_mle(const std::vector<double>& strengths);

/// The pivots' factors for samples of size n at confidence c (Monte Carlo, above).
struct WeibullPivots {
  std::size_t n = 0;
  double confidence = 0;
  double unbiasing = 0;      // b = 1 / mean(m_hat / m)
  double q_lo = 0, q_hi = 0; // quantiles (1 - c)/2 and (1 + c)/2 of m_hat / m
  double t_lo = 0, t_hi = 0; // the same of m_hat ln(sigma_0_hat / sigma_0)
};
WeibullPivots weibull_pivots(std::size_t n, double confidence = 0.9);

/// weibull_mle plus the unbiased modulus and the confidence bounds from `pivots` (of the same n).
WeibullFit weibull_fit(const std::vector<double>& strengths, const WeibullPivots& pivots);
/// The same with the pivots computed for this sample size.
WeibullFit weibull_fit(const std::vector<double>& strengths, double confidence = 0.9);

/// Median-rank probability of failure of the i-th smallest of n (i from 1): (i - 0.5) / n, the
/// estimator C1239 uses for the Weibull plot.
inline double weibull_plot_probability(std::size_t i, std::size_t n) {
  return (static_cast<double>(i) - 0.5) / static_cast<double>(n);
}

}  // namespace flexdem
