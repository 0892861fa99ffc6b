#include "analysis/weibull.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/portable_math.hpp"

namespace flexdem {

namespace {

// The likelihood equation's left side and its derivative in m, for samples x scaled by their
// largest value (so x^m cannot overflow).
void likelihood(const std::vector<double>& lx, double m, double& g, double& dg) {
  double s0 = 0, s1 = 0, s2 = 0, mean_l = 0;
  for (double l : lx) {
    const double p = pmath::exp(m * l);  // x^m with x = exp(l), l <= 0
    s0 += p, s1 += p * l, s2 += p * l * l;
    mean_l += l;
  }
  mean_l /= static_cast<double>(lx.size());
  g = s1 / s0 - 1.0 / m - mean_l;
  dg = (s2 * s0 - s1 * s1) / (s0 * s0) + 1.0 / (m * m);
}

WeibullFit mle_of_logs(std::vector<double> lx, double scale) {
  WeibullFit f;
  f.n = lx.size();
  // g(m) rises monotonically from -inf (m -> 0) to max(l) - mean(l) > 0: bracket and Newton.
  double lo = 1e-3, hi = 1.0, g = 0, dg = 0;
  likelihood(lx, hi, g, dg);
  for (int k = 0; k < 200 && g < 0; ++k) {
    lo = hi, hi *= 2;
    likelihood(lx, hi, g, dg);
  }
  double m = 0.5 * (lo + hi);
  for (int it = 0; it < 200; ++it) {
    likelihood(lx, m, g, dg);
    if (g > 0) hi = m; else lo = m;
    double next = m - g / dg;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);  // safeguard: bisect
    if (std::fabs(next - m) <= 1e-14 * m) {
      m = next;
      break;
    }
    m = next;
  }
  double s0 = 0;
  for (double l : lx) s0 += pmath::exp(m * l);
  f.m = m;
  f.sigma0_Pa = scale * pmath::pow(s0 / static_cast<double>(lx.size()), 1.0 / m);
  return f;
}

// The quantile q in [0, 1] of sorted values (linear interpolation).
double quantile(const std::vector<double>& v, double q) {
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto k = static_cast<std::size_t>(pos);
  if (k + 1 >= v.size()) return v.back();
  return v[k] + (pos - static_cast<double>(k)) * (v[k + 1] - v[k]);
}

// SplitMix64: a small, well-mixed generator for the Monte Carlo pivots (fixed seed).
struct SplitMix {
  std::uint64_t s;
  double uniform() {
    std::uint64_t z = (s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return (static_cast<double>(z >> 11) + 0.5) * 0x1.0p-53;
  }
};

}  // namespace

WeibullFit weibull_mle(const std::vector<double>& strengths) {
  if (strengths.size() < 2)
    throw std::invalid_argument("a Weibull fit needs at least two strengths");
  const double top = *std::max_element(strengths.begin(), strengths.end());
  std::vector<double> lx;
  for (double s : strengths) {
    if (!(s > 0) || !std::isfinite(s))
      throw std::invalid_argument("a Weibull fit needs finite positive strengths");
    lx.push_back(pmath::log(s / top));
  }
  if (std::all_of(lx.begin(), lx.end(), [&](double l) { return l == lx[0]; }))
    throw std::invalid_argument("a Weibull fit needs at least two different strengths");
  return mle_of_logs(std::move(lx), top);
}

WeibullPivots weibull_pivots(std::size_t n, double confidence) {
  if (!(confidence > 0 && confidence < 1))
    throw std::invalid_argument("the confidence of the Weibull bounds lies between 0 and 1");
  if (n < 2) throw std::invalid_argument("a Weibull fit needs at least two strengths");
  WeibullPivots pv;
  pv.n = n, pv.confidence = confidence;
  // Samples of the unit Weibull distribution (m = 1, sigma_0 = 1): s = -ln U.
  SplitMix rng{0x5eedull * 1000003u + n};
  std::vector<double> q(kWeibullPivotSamples), t(kWeibullPivotSamples), sample(n);
  double mean_ratio = 0;
  for (std::size_t r = 0; r < q.size(); ++r) {
    for (double& s : sample) s = -pmath::log(rng.uniform());
    const WeibullFit u = weibull_mle(sample);
    q[r] = u.m, t[r] = u.m * pmath::log(u.sigma0_Pa);
    mean_ratio += u.m;
  }
  mean_ratio /= static_cast<double>(q.size());
  std::sort(q.begin(), q.end());
  std::sort(t.begin(), t.end());
  const double lo = 0.5 * (1 - confidence), hi = 0.5 * (1 + confidence);
  pv.unbiasing = 1.0 / mean_ratio;
  pv.q_lo = quantile(q, lo), pv.q_hi = quantile(q, hi);
  pv.t_lo = quantile(t, lo), pv.t_hi = quantile(t, hi);
  return pv;
}

WeibullFit weibull_fit(const std::vector<double>& strengths, const WeibullPivots& pv) {
  if (pv.n != strengths.size())
    throw std::invalid_argument("weibull_fit: the pivots are for another sample size");
  WeibullFit f = weibull_mle(strengths);
  f.confidence = pv.confidence;
  f.m_unbiased = f.m * pv.unbiasing;
  f.m_lower = f.m / pv.q_hi, f.m_upper = f.m / pv.q_lo;
  f.sigma0_lower_Pa = f.sigma0_Pa * pmath::exp(-pv.t_hi / f.m);
  f.sigma0_upper_Pa = f.sigma0_Pa * pmath::exp(-pv.t_lo / f.m);
  return f;
}

WeibullFit weibull_fit(const std::vector<double>& strengths, double confidence) {
  return weibull_fit(strengths, weibull_pivots(strengths.size(), confidence));
}

}  // namespace flexdem
