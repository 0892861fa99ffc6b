// Portable elementary functions (core/portable_math.hpp): only +, -, *, /, sqrt, comparisons and
// exact exponent manipulation, so the same bits on every x86-64 CPU. Nothing here may be
// contracted into an FMA: the file relies on -ffp-contract=off (flexdem_options), and the golden
// test in tests/unit/core/test_portable_math.cpp fails if a contraction sneaks in.
//
// The algorithms follow the structure of Sun's fdlibm (exp, log, log1p, cbrt, the sin/cos kernels
// and the medium-size reduction by pi/2), whose published minimax coefficients are used; pow works
// in double-double arithmetic, and erfc uses polynomial fits of erfc(x) e^(x^2) made for this file
// (weighted least squares at Chebyshev nodes in 60-digit arithmetic, each coefficient rounded to
// double and the rest refitted; approximation error below 0.01 ulp).
#include "core/portable_math.hpp"

#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace flexdem::pmath {
namespace {

using Bits = std::uint64_t;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr Bits kMantissaMask = (Bits{1} << 52) - 1;

Bits bits_of(double x) {
  return std::bit_cast<Bits>(x);
}
double from_bits(Bits b) {
  return std::bit_cast<double>(b);
}

/// 2^n for n in [-1022, 1023], built from its bits (exact).
double pow2(int n) {
  return from_bits(static_cast<Bits>(n + 1023) << 52);
}

/// Biased exponent field of x (0 for zero and subnormals).
int biased_exponent(double x) {
  return static_cast<int>((bits_of(x) >> 52) & 0x7ff);
}

/// y * 2^k for |y| in [2^-16, 2^16] and any k, rounded once: the multiplications by powers of two
/// are exact except the last, which rounds a subnormal result or overflows to inf.
double scale(double y, int k) {
  if (k > 1023) return (y * pow2(1023)) * pow2(k - 1023 > 1023 ? 1023 : k - 1023);
  if (k >= -1022) return y * pow2(k);
  if (k < -1150) k = -1150;  // |y| 2^k < 2^-1134: rounds to 0 like any smaller k
  return (y * pow2(k + 128)) * pow2(-128);
}

// ---- double-double arithmetic (Knuth, Dekker): value hi + lo with |lo| <= ulp(hi) / 2 ----------

struct DD {
  double hi, lo;
};

/// a + b exactly, for |a| >= |b| (or a = 0).
DD fast_two_sum(double a, double b) {
  const double s = a + b;
  return {s, b - (s - a)};
}

/// a + b exactly, any order.
DD two_sum(double a, double b) {
  const double s = a + b;
  const double bb = s - a;
  return {s, (a - (s - bb)) + (b - bb)};
}

/// a * b exactly (Dekker; |a|, |b| < 2^995 so the splitting does not overflow).
DD two_prod(double a, double b) {
  constexpr double kSplit = 134217729.0;  // 2^27 + 1
  const double p = a * b;
  const double ca = kSplit * a, cb = kSplit * b;
  const double ah = ca - (ca - a), al = a - ah;
  const double bh = cb - (cb - b), bl = b - bh;
  return {p, ((ah * bh - p) + ah * bl + al * bh) + al * bl};
}

DD dd_add(DD a, DD b) {
  const DD s = two_sum(a.hi, b.hi);
  return fast_two_sum(s.hi, s.lo + (a.lo + b.lo));
}

DD dd_mul(DD a, DD b) {
  const DD p = two_prod(a.hi, b.hi);
  return fast_two_sum(p.hi, p.lo + (a.hi * b.lo + a.lo * b.hi));
}

DD dd_mul(DD a, double b) {
  const DD p = two_prod(a.hi, b);
  return fast_two_sum(p.hi, p.lo + a.lo * b);
}

DD dd_div(DD a, DD b) {
  const double q1 = a.hi / b.hi;
  const DD r = dd_add(a, dd_mul(b, -q1));  // a - q1 b, nearly exact
  return fast_two_sum(q1, r.hi / b.hi);
}

// ---- exp ----------------------------------------------------------------------------------------

// ln 2 in two parts for the reduction: kLn2Hi has 32 significant bits, so k * kLn2Hi is exact for
// |k| < 2^21, and kLn2Hi + kLn2Lo = ln 2 to 2^-85 relative.
constexpr double kLn2Hi = 6.93147180369123816490e-01;
constexpr double kLn2Lo = 1.90821492927058770002e-10;
constexpr double kInvLn2 = 1.44269504088896338700e+00;

/// e^(xh + xl) = 2^k (1 + q), q = q_hi + q_lo, for |xh| <= 800 and |xl| <= ulp(xh); q's error is
/// below 2^-56.
struct ExpParts {
  int k;
  DD q;
};

ExpParts exp_parts(double xh, double xl) {
  // Reduction: x = k ln2 + r, |r| <= ~ln2 / 2, r = hi - lo with hi exact (Sterbenz).
  const int k = static_cast<int>(xh * kInvLn2 + (xh < 0 ? -0.5 : 0.5));
  const double dk = k;
  const double hi = xh - dk * kLn2Hi;
  const double lo = dk * kLn2Lo - xl;
  const double r = hi - lo;
  // fdlibm: R(r) = r (e^r + 1) / (e^r - 1) = 2 + r^2/6 - ... ~ 2 + P(r^2) (minimax, error below
  // 2^-58.8 on |r| <= 0.347, checked); with c = r - P(r^2), e^r = 1 + r + r c / (2 - c). fdlibm
  // rounds 1 + (hi - lo) + r c / (2 - c) in one go; here hi - lo stays exact (two_sum) and the
  // rounding is left to the caller, which saves ~0.3 ulp.
  constexpr double P1 = 1.66666666666666019037e-01, P2 = -2.77777777770155933842e-03,
                   P3 = 6.61375632143793436117e-05, P4 = -1.65339022054652515390e-06,
                   P5 = 4.13813679705723846039e-08;
  const double z = r * r;
  const double c = r - z * (P1 + z * (P2 + z * (P3 + z * (P4 + z * P5))));
  const DD d = two_sum(hi, -lo);
  return {k, fast_two_sum(d.hi, d.lo + (r * c) / (2.0 - c))};
}

/// g e^x for e = exp_parts(x) and a double-double g with |g| in [2^-15, 2^15]: g (1 + q) summed
/// exactly up to terms of 2^-106, rounded once, then scaled by 2^k (a second rounding only for a
/// subnormal result).
double times_exp(DD g, ExpParts e) {
  const DD p = two_prod(g.hi, e.q.hi);
  const DD s = two_sum(g.hi, p.hi);
  return scale(s.hi + (s.lo + (p.lo + (g.lo + (g.lo * e.q.hi + g.hi * e.q.lo)))), e.k);
}

// ---- log ----------------------------------------------------------------------------------------

constexpr double kSqrt2 = 1.4142135623730951;

/// x = 2^k m with m in [sqrt(2)/2, sqrt(2)), for finite x > 0 (subnormals included).
struct Split {
  int k;
  double m;
};

Split split_exponent(double x) {
  int k = 0;
  if (biased_exponent(x) == 0) {  // subnormal: make it normal, exactly
    x *= 0x1p54;
    k = -54;
  }
  k += biased_exponent(x) - 1023;
  double m = from_bits((bits_of(x) & kMantissaMask) | (Bits{1023} << 52));  // in [1, 2)
  if (m >= kSqrt2) {
    m *= 0.5;
    ++k;
  }
  return {k, m};
}

/// k ln2 + log(1 + f) + c for 1 + f in [sqrt(2)/2, sqrt(2)) and a tiny correction c (fdlibm's
/// log/log1p): with s = f / (2 + f), log(1 + f) = 2 atanh(s) = f - f^2/2 + s (f^2/2 + R(s^2)),
/// R(z) = 2z/3 + 2z^2/5 + ... (minimax, error below 2^-58.4 for |s| <= 0.1716, checked).
double log_kernel(int k, double f, double c) {
  constexpr double L1 = 6.666666666666735130e-01, L2 = 3.999999999940941908e-01,
                   L3 = 2.857142874366239149e-01, L4 = 2.222219843214978396e-01,
                   L5 = 1.818357216161805012e-01, L6 = 1.531383769920937332e-01,
                   L7 = 1.479819860511658591e-01;
  const double s = f / (2.0 + f);
  const double z = s * s;
  const double R = z * (L1 + z * (L2 + z * (L3 + z * (L4 + z * (L5 + z * (L6 + z * L7))))));
  const double hfsq = 0.5 * f * f;
  const double dk = k;
  return dk * kLn2Hi - ((hfsq - (s * (hfsq + R) + (dk * kLn2Lo + c))) - f);
}

/// log(x) as a double-double for finite x > 0, relative error below 2^-70 (measured 2^-70.7
/// against 50-digit values; the double-precision tail of the series dominates). log(x) = k ln2 + 2
/// atanh(s), s = (m - 1) / (m + 1), |s| <= 0.1716; atanh(s) / s = sum s^(2j) / (2j + 1), the terms
/// up to s^4/5 in double-double.
DD log_dd(double x) {
  constexpr DD kLn2{0.6931471805599453, 2.3190468138462996e-17};
  constexpr DD kThird{0.3333333333333333, 1.850371707708594e-17};
  constexpr DD kFifth{0.2, -1.1102230246251566e-17};
  const Split sp = split_exponent(x);
  const double f = sp.m - 1.0;  // exact
  const DD s = dd_div({f, 0.0}, two_sum(2.0, f));
  const DD s2 = dd_mul(s, s);
  const double z = s2.hi;
  // 1/7 + z/9 + ... + z^10/27: the first neglected term, z^11/29 <= 2^-60.8, is 2^-76 of 1.
  const double tail =
      0.14285714285714285 +
      z * (0.1111111111111111 +
           z * (0.09090909090909091 +
                z * (0.07692307692307693 +
                     z * (0.06666666666666667 +
                          z * (0.058823529411764705 +
                               z * (0.05263157894736842 +
                                    z * (0.047619047619047616 +
                                         z * (0.043478260869565216 +
                                              z * (0.04 + z * 0.037037037037037035)))))))));
  DD series = dd_add(kFifth, dd_mul(s2, tail));
  series = dd_add(kThird, dd_mul(s2, series));
  series = dd_add({1.0, 0.0}, dd_mul(s2, series));
  const DD log_m = dd_mul(s, series);
  const DD two_log_m{2.0 * log_m.hi, 2.0 * log_m.lo};
  const double dk = sp.k;
  const DD k_ln2 = dd_mul(kLn2, dk);
  return dd_add(k_ln2, two_log_m);
}

// ---- sin, cos -----------------------------------------------------------------------------------

/// Sine on [-pi/4, pi/4] of x + y, |y| <= ulp(x) / 2 (fdlibm __kernel_sin): sin(x)/x ~ 1 + S(x^2),
/// minimax error below 2^-58.
double sin_kernel(double x, double y) {
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                   S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                   S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  const double z = x * x;
  const double v = z * x;
  const double r = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
  return x - ((z * (0.5 * y - v * r) - y) - v * S1);
}

/// Cosine on [-pi/4, pi/4] of x + y (fdlibm __kernel_cos, with FreeBSD's exact correction of
/// 1 - x^2/2): cos(x) ~ 1 - x^2/2 + x^4 C(x^2), minimax error below 2^-58.
double cos_kernel(double x, double y) {
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                   C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                   C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const double z = x * x;
  const double r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
  const double hz = 0.5 * z;
  const double w = 1.0 - hz;
  return w + (((1.0 - w) - hz) + (z * r - x * y));  // (1 - w) - hz: the rounding error of w
}

constexpr double kSinCosLimit = 1647099.3291652855;  // 2^20 pi/2

/// x = n pi/2 + (y0 + y1), |y0 + y1| <= ~pi/4, for |x| < kSinCosLimit (fdlibm's medium-size
/// reduction). pi/2 comes in three parts of at most 32 bits, so n * part is exact for n < 2^21,
/// each with its tail; the second and third parts are used only when the first cancels many bits.
int reduce_pio2(double x, double& y0, double& y1) {
  constexpr double kInvPio2 = 6.36619772367581382433e-01;
  constexpr double kPio2_1 = 1.57079632673412561417e+00, kPio2_1t = 6.07710050650619224932e-11;
  constexpr double kPio2_2 = 6.07710050630396597660e-11, kPio2_2t = 2.02226624879595063154e-21;
  constexpr double kPio2_3 = 2.02226624871116645580e-21, kPio2_3t = 8.47842766036889956997e-32;
  const double t = x < 0 ? -x : x;
  if (t <= 0.78539816339744828) {  // pi/4: no reduction
    y0 = x;
    y1 = 0.0;
    return 0;
  }
  const int n = static_cast<int>(t * kInvPio2 + 0.5);
  const double fn = n;
  double r = t - fn * kPio2_1;  // exact
  double w = fn * kPio2_1t;
  y0 = r - w;
  const int ex = biased_exponent(t);
  if (ex - biased_exponent(y0) > 16) {  // cancellation: use 118 bits of pi/2
    double u = r;
    w = fn * kPio2_2;
    r = u - w;
    w = fn * kPio2_2t - ((u - r) - w);
    y0 = r - w;
    if (ex - biased_exponent(y0) > 49) {  // still more: 151 bits
      u = r;
      w = fn * kPio2_3;
      r = u - w;
      w = fn * kPio2_3t - ((u - r) - w);
      y0 = r - w;
    }
  }
  y1 = (r - y0) - w;
  if (x < 0) {
    y0 = -y0;
    y1 = -y1;
    return -n;
  }
  return n;
}

// ---- erfc ---------------------------------------------------------------------------------------

/// sum c[i] t^i, Horner.
template <std::size_t N>
double horner(const double (&c)[N], double t) {
  double p = c[N - 1];
  for (std::size_t i = N - 1; i-- > 0;) p = c[i] + t * p;
  return p;
}

/// c0 + t * (c[0] + c[1] t + ...) as a double-double, c0 a double-double; only the Horner sum of
/// the c[i] is rounded.
template <std::size_t N>
DD dd_poly(DD c0, const double (&c)[N], double t) {
  const DD p = two_prod(t, horner(c, t));
  const DD s = two_sum(c0.hi, p.hi);
  return fast_two_sum(s.hi, s.lo + (p.lo + c0.lo));
}

/// erfcx(x) = erfc(x) e^(x^2) for x in [0.5, 27.5], as a double-double (error ~0.3 ulp).
DD erfcx(double x) {
  if (x < 1.5) {  // t = x - 1 in [-0.5, 0.5]
    constexpr DD c0{0.427583576155807, 5.531306663683821e-18};
    static constexpr double c[] = {
        -0.27321201478389856,   0.15437156137190824,     -0.0792269689413275,
        0.03757229621531182,    -0.0166618690903788,     0.00697014237409065,
        -0.0027690647765983576, 0.0010502694177393127,   -0.0003819545200916969,
        0.0001336627660689036,  -4.5143957068756384e-05, 1.4754591170592268e-05,
        -4.675481339591264e-06, 1.4340855668400622e-06,  -4.3083506366509455e-07,
        1.3780170161409286e-07, -3.828668214544797e-08};
    return dd_poly(c0, c, x - 1.0);
  }
  if (x < 2.5) {  // t = x - 2 in [-0.5, 0.5]
    constexpr DD c0{0.25539567631050575, -4.282410491649091e-18};
    static constexpr double c[] = {
        -0.1067964618534896,     0.04180275260352655,     -0.015460637764291608,
        0.00544073853747237,     -0.0018316642757117189,  0.0005924699953264166,
        -0.00018477836774129556, 5.572831537280359e-05,   -1.6293712406908064e-05,
        4.628173837584541e-06,   -1.2795689058304503e-06, 3.448660822707945e-07,
        -9.055083008511839e-08,  2.329564970639829e-08,   -6.279172613290674e-09,
        1.5433591500965926e-09};
    return dd_poly(c0, c, x - 2.0);
  }
  // x erfcx(x) as a polynomial in v = 1/x - 7/32, v in [-0.182, 0.182], then divided by x.
  constexpr DD c0{0.5515599761454456, -1.6557636816395965e-17};
  static constexpr double c[] = {-0.10831513667120968, -0.18844093868058676, 0.2201071917311685,
                                 0.02060663334034729,  -0.35045816579252054, 0.4091905320234134,
                                 0.13407934031198063,  -1.1555760501578303,  1.641414229039396,
                                 0.16851449447096575,  -5.205957107000694,   10.2526868561541,
                                 -4.880205275933886,   -24.892764617233535,  77.35193179379921,
                                 -100.21332424712642,  -68.3057563668548,    731.3886921111072,
                                 -1360.3164986415272,  -1214.8010562054071,  5289.895035730058};
  const DD h = dd_poly(c0, c, 1.0 / x - 0.21875);
  const double g = h.hi / x;
  const DD gx = two_prod(g, x);
  return fast_two_sum(g, ((h.hi - gx.hi) - gx.lo + h.lo) / x);
}

/// erfc(x) for x in [0.5, 27.5]: erfcx(x) e^(-x^2), with -x^2 as a double-double and one final
/// rounding (times_exp).
double erfc_tail(double x) {
  const DD x2 = two_prod(x, x);
  return times_exp(erfcx(x), exp_parts(-x2.hi, -x2.lo));
}

}  // namespace

double exp(double x) {
  if (x != x) return x + x;
  if (x > 709.782712893383973096) return kInf;
  if (x < -745.13321910194110842) return 0.0;
  return times_exp({1.0, 0.0}, exp_parts(x, 0.0));
}

double log(double x) {
  if (x != x) return x + x;
  if (x < 0) return kNaN;
  if (x == 0) return -kInf;
  if (x == kInf) return kInf;
  const Split sp = split_exponent(x);
  return log_kernel(sp.k, sp.m - 1.0, 0.0);  // m - 1 is exact
}

double log1p(double x) {
  if (x != x) return x + x;
  if (x < -1.0) return kNaN;
  if (x == -1.0) return -kInf;
  if (x == kInf) return kInf;
  if (x == 0) return x;  // keeps the sign of -0
  if (x > -0.2928932188134525 && x < 0.41421356237309503) return log_kernel(0, x, 0.0);
  // u = 1 + x rounded; log1p(x) = log(u) + log(1 + (1 + x - u)/u) ~ log(u) + c with c the
  // rounding error of u divided by u (fdlibm). Beyond 2^53, u = x and c is below 2^-53 / x.
  const double u = 1.0 + x;
  const double c = x < 0x1p53 ? (x > 1.0 ? 1.0 - (u - x) : x - (u - 1.0)) / u : 0.0;
  const Split sp = split_exponent(u);
  return log_kernel(sp.k, sp.m - 1.0, c);
}

double cbrt(double x) {
  if (x != x || x == 0 || x == kInf || x == -kInf) return x + x;
  double a = x < 0 ? -x : x;
  double unscale = 1.0;
  if (biased_exponent(a) == 0) {  // subnormal: cbrt(2^54 a) = 2^18 cbrt(a)
    a *= 0x1p54;
    unscale = 0x1p-18;
  }
  // First guess to about 5 bits: a third of the bit pattern plus a bias (fdlibm's B1) divides
  // the exponent by three and roughly the mantissa too.
  double t = from_bits(bits_of(a) / 3 + (Bits{715094163} << 32));
  // Three Newton steps t <- t - (t - a / t^2) / 3: relative error 3e-2 -> 1e-3 -> 1e-6 -> 1e-12.
  for (int i = 0; i < 3; ++i) t = t - (t - a / (t * t)) / 3.0;
  // Round up to 21 significant bits, so t > cbrt(a) with relative error below 2^-20 and t * t is
  // exact; then one Halley step t (t^3 + 2a) / (2 t^3 + a) to within 0.667 ulp (fdlibm).
  t = from_bits((bits_of(t) & ~Bits{0xffffffff}) + (Bits{1} << 32));
  const double s = t * t;
  double r = a / s;
  const double w = t + t;
  r = (r - t) / (w + r);
  t = t + t * r;
  t *= unscale;
  return x < 0 ? -t : t;
}

double pow(double x, double y) {
  if (y == 0 || x == 1.0) return 1.0;
  if (x != x || y != y) return x + y;
  if (x < 0) return kNaN;
  if (y == 1.0) return x;
  if (y == 2.0) return x * x;
  if (x == 0) return y > 0 ? 0.0 : kInf;
  if (x == kInf) return y > 0 ? kInf : 0.0;
  if (y == 0.5) return std::sqrt(x);
  // |log x| >= 2^-53 for x != 1, so |y| >= 2^64 (or inf) over- or underflows: this also keeps
  // y small enough for the Dekker splitting below.
  const bool grows = (x > 1.0) == (y > 0);
  if (y > 0x1p64 || y < -0x1p64) return grows ? kInf : 0.0;
  // x^y = e^(y log x) with y log x as a double-double: its error, ~2^-70 relative, adds less
  // than 2^-60 to the result, so the error is that of exp (below 1 ulp).
  const DD z = dd_mul(log_dd(x), y);
  if (z.hi > 710.0) return kInf;
  if (z.hi < -746.0) return 0.0;
  return times_exp({1.0, 0.0}, exp_parts(z.hi, z.lo));
}

double sin(double x) {
  if (!(x > -kSinCosLimit && x < kSinCosLimit)) return kNaN;  // NaN, inf, out of range
  double y0, y1;
  switch (reduce_pio2(x, y0, y1) & 3) {
    case 0:
      return sin_kernel(y0, y1);
    case 1:
      return cos_kernel(y0, y1);
    case 2:
      return -sin_kernel(y0, y1);
    default:
      return -cos_kernel(y0, y1);
  }
}

double cos(double x) {
  if (!(x > -kSinCosLimit && x < kSinCosLimit)) return kNaN;
  double y0, y1;
  switch (reduce_pio2(x, y0, y1) & 3) {
    case 0:
      return cos_kernel(y0, y1);
    case 1:
      return -sin_kernel(y0, y1);
    case 2:
      return -cos_kernel(y0, y1);
    default:
      return sin_kernel(y0, y1);
  }
}

double erfc(double x) {
  if (x != x) return x + x;
  if (x < -6.0) return 2.0;                // erfc(-6) = 2 - 2.2e-17 already rounds to 2
  if (x > 27.226017111108362) return 0.0;  // erfc(x) < 2^-1075: rounds to 0
  const double a = x < 0 ? -x : x;
  if (a >= 0.5) return x > 0 ? erfc_tail(a) : 2.0 - erfc_tail(a);
  // |x| < 0.5: erf(x) = x + x y, y = erf(x)/x - 1 as a polynomial in x^2 (error below 2^-53 of y,
  // so below 2^-56 of erf). erfc = 1 - erf, arranged (fdlibm) so that no bits cancel.
  static constexpr double c[] = {
      0.1283791670955126,    -0.37612638903184087,   0.11283791670982071,   -0.02686617065519194,
      0.0052239778335531565, -0.0008548353062481596, 0.0001205738542087334, -1.5028227976888668e-05,
      1.961611249534055e-06, -7.078695112664618e-07, 4.176898330564432e-07};
  const double y = horner(c, x * x);
  if (x < 0.25) return 1.0 - (x + x * y);  // includes all of (-0.5, 0): 1 + erf(|x|) in (1, 1.52)
  return 0.5 - ((x - 0.5) + x * y);        // x - 0.5 exact
}

}  // namespace flexdem::pmath
