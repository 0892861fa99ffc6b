#include "specimen/psd.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "core/portable_math.hpp"

namespace flexdem::specimen {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Tolerance on the table's end values Q3 = 0 and Q3 = 1 (tables read from files in percent or
// with rounded fractions); only differences of Q3 are used, so the ends need not be exact.
constexpr double kQ3EndTol = 1e-9;

/// Shortest round-trip decimal, so messages show the numbers exactly as the user wrote them.
std::string num(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

[[noreturn]] void fail(const std::string& msg) { throw std::invalid_argument(msg); }

/// Uniform in the open interval (0, 1) from the raw 64-bit draw: 53 random bits, centred in
/// their cell. Independent of the standard library's distribution implementations.
double uniform_open(std::mt19937_64& rng) {
  return (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53;
}

/// Standard normal CDF.
double Phi(double x) { return 0.5 * pmath::erfc(-x / std::numbers::sqrt2); }

/// Inverse standard normal CDF for p in (0, 1): Acklam's rational approximation (relative error
/// 1.15e-9) refined by one Halley step on Phi, which gives close to full double precision.
double Phi_inv(double p) {
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                                 -2.759285104469687e+02, 1.383577518672690e+02,
                                 -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                                 -1.556989798598866e+02, 6.680131188771972e+01,
                                 -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                                 -2.400758277161838e+00, -2.549732539343734e+00,
                                 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                                 2.445134137142996e+00, 3.754408661907416e+00};
  constexpr double p_low = 0.02425;
  double x;
  if (p < p_low) {
    const double q = std::sqrt(-2 * pmath::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else if (p <= 1 - p_low) {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  } else {
    const double q = std::sqrt(-2 * pmath::log1p(-p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  // Halley step: e = Phi(x) - p, u = e / phi(x).
  const double e = Phi(x) - p;
  const double u = e * std::sqrt(2 * std::numbers::pi) * pmath::exp(0.5 * x * x);
  return x - u / (1 + 0.5 * x * u);
}

/// A standard normal truncated to [a, b] (either may be infinite), sampled and evaluated by the
/// inverse CDF. When the window lies in the upper tail it is mirrored into the lower tail, where
/// Phi keeps full relative precision.
struct TruncatedNormal {
  bool mirrored = false;
  double a = -kInf, b = kInf;  // window in the (possibly mirrored) variable
  double pa = 0, pb = 1;       // Phi at its ends
  TruncatedNormal(double lo, double hi) {
    mirrored = lo > 0;
    a = mirrored ? -hi : lo;
    b = mirrored ? -lo : hi;
    pa = Phi(a);
    pb = Phi(b);
  }
  bool empty() const { return !(pb > pa); }
  /// Quantile at the probability fraction u in [0, 1] of the window (of the original variable).
  double quantile(double u) const {
    const double p = mirrored ? pb - u * (pb - pa) : pa + u * (pb - pa);
    double z = (p <= 0) ? a : (p >= 1) ? b : Phi_inv(p);
    z = std::clamp(z, a, b);
    return mirrored ? -z : z;
  }
  /// Fraction of the window's probability below z.
  double cdf(double z) const {
    if (mirrored) {  // P(Z < z) = P(-Z > -z) in the mirrored variable
      const double m = std::clamp(-z, a, b);
      return (pb - Phi(m)) / (pb - pa);
    }
    const double m = std::clamp(z, a, b);
    return (Phi(m) - pa) / (pb - pa);
  }
};

void check_common(const PsdSpec& s) {
  if (!std::isfinite(s.d_min_m) || s.d_min_m < 0)
    fail("psd: d_min_m must be >= 0 (0 = no bound), got " + num(s.d_min_m));
  if (!std::isfinite(s.d_max_m) || s.d_max_m < 0)
    fail("psd: d_max_m must be >= 0 (0 = no bound), got " + num(s.d_max_m));
  if (s.d_min_m > 0 && s.d_max_m > 0 && !(s.d_max_m > s.d_min_m))
    fail("psd: d_max_m = " + num(s.d_max_m) + " must be greater than d_min_m = " +
         num(s.d_min_m));
}

// ---- log-normal ----

struct Lognormal {
  double d50, sigma;
  double d_lo, d_hi;  // diameter window after all truncation (0 / inf = open)
  TruncatedNormal mass, number;
};

Lognormal lognormal_setup(const PsdSpec& s) {
  if (!std::isfinite(s.d50_3_m) || !(s.d50_3_m > 0))
    fail("psd.lognormal: d50_3_m must be > 0, got " + num(s.d50_3_m));
  if (!std::isfinite(s.sigma_ln) || !(s.sigma_ln > 0))
    fail("psd.lognormal: sigma_ln must be > 0, got " + num(s.sigma_ln));
  if (!std::isfinite(s.truncate_sigma) || s.truncate_sigma < 0)
    fail("psd.lognormal: truncate_sigma must be >= 0 (0 = no truncation), got " +
         num(s.truncate_sigma));
  check_common(s);
  const double t = s.truncate_sigma, sg = s.sigma_ln;
  double lo = t > 0 ? s.d50_3_m * pmath::exp(-t * sg) : 0.0;
  double hi = t > 0 ? s.d50_3_m * pmath::exp(t * sg) : kInf;
  if (s.d_min_m > 0) lo = std::max(lo, s.d_min_m);
  if (s.d_max_m > 0) hi = std::min(hi, s.d_max_m);
  std::string window = "[";  // appended piecewise: GCC 12 warns falsely (-Wrestrict) on "[" + s
  window.append(num(lo)).append(", ").append(num(hi)).append("] m");
  if (!(hi > lo))
    fail("psd: truncation removes everything: the diameter window " + window +
         " (d50_3_m +- truncate_sigma * sigma_ln, intersected with d_min_m/d_max_m) is empty");
  // Standardised windows of ln d: mass distribution N(ln d50, sg), number N(ln d50 - 3 sg^2, sg).
  auto z = [&](double d, double mu) {
    if (d <= 0) return -kInf;
    if (std::isinf(d)) return kInf;
    return (pmath::log(d) - mu) / sg;
  };
  const double mu3 = pmath::log(s.d50_3_m), mu0 = mu3 - 3 * sg * sg;
  Lognormal L{s.d50_3_m, sg, lo, hi, TruncatedNormal(z(lo, mu3), z(hi, mu3)),
              TruncatedNormal(z(lo, mu0), z(hi, mu0))};
  if (L.mass.empty())
    fail("psd: truncation removes everything: the diameter window " + window +
         " holds no mass of the log-normal (it lies too far in a tail)");
  if (L.number.empty())
    fail("psd: truncation removes everything: the diameter window " + window +
         " holds no particles of the number distribution (sigma_ln too large?)");
  return L;
}

// ---- table ----

struct TableInterval {
  double a, b;       // diameter range after truncation [m]
  double density;    // mass density dQ3/dd on it [1/m], constant
  double mass;       // density * (b - a)
  double number;     // number weight ∝ density * integral of d^-3 = density (a^-2 - b^-2) / 2
};

struct Table {
  std::vector<TableInterval> iv;  // only intervals with mass
  double total_mass = 0;
};

void check_table(const PsdSpec& s) {
  const auto& d = s.table_d_m;
  const auto& q = s.table_Q3;
  if (d.size() != q.size())
    fail("psd.table: table_d_m and table_Q3 sizes differ (" + std::to_string(d.size()) + " vs " +
         std::to_string(q.size()) + ")");
  if (d.size() < 2)
    fail("psd.table: needs at least 2 points, got " + std::to_string(d.size()));
  for (std::size_t k = 0; k < d.size(); ++k) {
    const std::string ks = std::to_string(k);
    if (!std::isfinite(d[k])) fail("psd.table: d[" + ks + "] is not finite: " + num(d[k]));
    if (!std::isfinite(q[k])) fail("psd.table: Q3[" + ks + "] is not finite: " + num(q[k]));
    if (!(d[k] > 0)) fail("psd.table: d must be positive: d[" + ks + "] = " + num(d[k]));
    if (k > 0 && !(d[k] > d[k - 1]))
      fail("psd.table: d is not strictly increasing: d[" + ks + "] = " + num(d[k]) + " <= d[" +
           std::to_string(k - 1) + "] = " + num(d[k - 1]));
  }
  if (std::abs(q.front()) > kQ3EndTol)
    fail("psd.table: first Q3 must be 0: Q3[0] = " + num(q.front()));
  for (std::size_t k = 1; k < q.size(); ++k)
    if (q[k] < q[k - 1])
      fail("psd.table: Q3 is not monotone: Q3[" + std::to_string(k) + "] = " + num(q[k]) +
           " < Q3[" + std::to_string(k - 1) + "] = " + num(q[k - 1]));
  if (std::abs(q.back() - 1) > kQ3EndTol)
    fail("psd.table: last Q3 must be 1: Q3[" + std::to_string(q.size() - 1) +
         "] = " + num(q.back()));
  check_common(s);
}

Table table_setup(const PsdSpec& s) {
  check_table(s);
  const auto& d = s.table_d_m;
  const auto& q = s.table_Q3;
  const double lo = s.d_min_m > 0 ? s.d_min_m : 0.0;
  const double hi = s.d_max_m > 0 ? s.d_max_m : kInf;
  Table t;
  for (std::size_t k = 0; k + 1 < d.size(); ++k) {
    const double dq = q[k + 1] - q[k];
    if (!(dq > 0)) continue;
    const double a = std::max(d[k], lo), b = std::min(d[k + 1], hi);
    if (!(b > a)) continue;
    TableInterval I;
    I.a = a;
    I.b = b;
    I.density = dq / (d[k + 1] - d[k]);
    I.mass = I.density * (b - a);
    I.number = 0.5 * I.density * (1 / (a * a) - 1 / (b * b));
    t.iv.push_back(I);
    t.total_mass += I.mass;
  }
  if (t.iv.empty())
    fail("psd: truncation removes everything: no mass of the table (" + num(d.front()) + " to " +
         num(d.back()) + " m) lies within [d_min_m, d_max_m] = [" + num(lo) + ", " + num(hi) +
         "] m");
  return t;
}

void check_kind(const PsdSpec& s) {
  if (s.kind != "lognormal" && s.kind != "table")
    fail("psd.kind: unknown kind '" + s.kind + "' (expected 'lognormal' or 'table')");
}

void check_diameters(const std::vector<double>& d, const char* what) {
  if (d.empty()) fail(std::string(what) + ": no diameters");
  for (std::size_t i = 0; i < d.size(); ++i)
    if (!std::isfinite(d[i]) || !(d[i] > 0))
      fail(std::string(what) + ": diameter " + std::to_string(i) +
           " must be positive and finite, got " + num(d[i]));
}

/// Weighted quantile with particle i at (W_{<i} + w_i / 2) / W; d sorted ascending.
double weighted_quantile(const std::vector<double>& d, const std::vector<double>& w, double q) {
  double total = 0;
  for (double x : w) total += x;
  double before = 0;
  double prev_pos = 0, prev_d = d.front();
  for (std::size_t i = 0; i < d.size(); ++i) {
    const double pos = (before + 0.5 * w[i]) / total;
    if (q <= pos) {
      if (i == 0) return d.front();
      const double f = (pos > prev_pos) ? (q - prev_pos) / (pos - prev_pos) : 1.0;
      return prev_d + f * (d[i] - prev_d);
    }
    before += w[i];
    prev_pos = pos;
    prev_d = d[i];
  }
  return d.back();
}

void check_q(double q, const char* what) {
  if (!(q >= 0 && q <= 1)) fail(std::string(what) + ": q must be in [0, 1], got " + num(q));
}

}  // namespace

void validate(const PsdSpec& s) {
  check_kind(s);
  if (s.kind == "lognormal") lognormal_setup(s);
  else table_setup(s);
}

std::vector<double> draw_diameters(const PsdSpec& s, std::size_t n, std::mt19937_64& rng) {
  check_kind(s);
  std::vector<double> out;
  out.reserve(n);
  if (s.kind == "lognormal") {
    const Lognormal L = lognormal_setup(s);
    const double mu0 = pmath::log(L.d50) - 3 * L.sigma * L.sigma;
    for (std::size_t i = 0; i < n; ++i) {
      const double z = L.number.quantile(uniform_open(rng));
      out.push_back(std::clamp(pmath::exp(mu0 + L.sigma * z), L.d_lo, L.d_hi));
    }
    return out;
  }
  const Table t = table_setup(s);
  std::vector<double> cum(t.iv.size());
  double acc = 0;
  for (std::size_t k = 0; k < t.iv.size(); ++k) cum[k] = (acc += t.iv[k].number);
  for (std::size_t i = 0; i < n; ++i) {
    const double u = uniform_open(rng) * acc;
    const std::size_t k = std::min<std::size_t>(
        static_cast<std::size_t>(std::upper_bound(cum.begin(), cum.end(), u) - cum.begin()),
        t.iv.size() - 1);
    const TableInterval& I = t.iv[k];
    // Inverse CDF of d^-3 on [a, b]: F(d) = (a^-2 - d^-2) / (a^-2 - b^-2).
    const double ia2 = 1 / (I.a * I.a), ib2 = 1 / (I.b * I.b);
    const double v = uniform_open(rng);
    out.push_back(std::clamp(1 / std::sqrt(ia2 - v * (ia2 - ib2)), I.a, I.b));
  }
  return out;
}

double rescale_to_solid_volume(std::vector<double>& d, double volume_m3) {
  check_diameters(d, "rescale_to_solid_volume");
  if (!std::isfinite(volume_m3) || !(volume_m3 > 0))
    fail("rescale_to_solid_volume: volume must be > 0, got " + num(volume_m3));
  auto volume = [&] {
    double v = 0;
    for (double x : d) v += x * x * x;
    return std::numbers::pi / 6 * v;
  };
  // Two passes: the second removes the rounding left by the first (cube root, products).
  double factor = 1;
  for (int pass = 0; pass < 2; ++pass) {
    const double f = pmath::cbrt(volume_m3 / volume());
    for (double& x : d) x *= f;
    factor *= f;
  }
  return factor;
}

double mass_quantile(std::vector<double> d, double q) {
  check_diameters(d, "mass_quantile");
  check_q(q, "mass_quantile");
  std::sort(d.begin(), d.end());
  std::vector<double> w(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) w[i] = d[i] * d[i] * d[i];
  return weighted_quantile(d, w, q);
}

double number_quantile(std::vector<double> d, double q) {
  check_diameters(d, "number_quantile");
  check_q(q, "number_quantile");
  std::sort(d.begin(), d.end());
  return weighted_quantile(d, std::vector<double>(d.size(), 1.0), q);
}

double theoretical_Q3(const PsdSpec& s, double d_m) {
  check_kind(s);
  if (s.kind == "lognormal") {
    const Lognormal L = lognormal_setup(s);
    if (d_m <= L.d_lo) return 0;
    if (d_m >= L.d_hi) return 1;
    return std::clamp(L.mass.cdf((pmath::log(d_m) - pmath::log(L.d50)) / L.sigma), 0.0, 1.0);
  }
  const Table t = table_setup(s);
  double below = 0;
  for (const TableInterval& I : t.iv) {
    if (d_m >= I.b) below += I.mass;
    else if (d_m > I.a) below += I.density * (d_m - I.a);
  }
  return std::clamp(below / t.total_mass, 0.0, 1.0);
}

double theoretical_d50_3(const PsdSpec& s) {
  check_kind(s);
  if (s.kind == "lognormal") {
    const Lognormal L = lognormal_setup(s);
    return std::clamp(L.d50 * pmath::exp(L.sigma * L.mass.quantile(0.5)), L.d_lo, L.d_hi);
  }
  const Table t = table_setup(s);
  const double half = 0.5 * t.total_mass;
  double below = 0;
  for (const TableInterval& I : t.iv) {
    if (below + I.mass >= half) return I.a + (half - below) / I.density;
    below += I.mass;
  }
  return t.iv.back().b;
}

}  // namespace flexdem::specimen
