#pragma once
// Elementary functions that give the same bits on every x86-64 CPU.
//
// glibc's libm picks CPU-specific variants at run time (ifunc): on a CPU without FMA, exp, log,
// erfc, cos and pow return different bits for some inputs than on one with FMA. These functions
// are built only from +, -, *, / and std::sqrt (all correctly rounded IEEE operations, so the same
// everywhere once the build has no FMA contraction: -ffp-contract=off in flexdem_options), from
// comparisons and from exact bit manipulation of the exponent. They call no libm function, use
// no long double and no fma.
//
// Accuracy, in units in the last place of the double result, measured against the long double
// libm functions: the first figure over 10^6 random arguments per range as in
// tests/unit/core/test_portable_math.cpp, the second over 10^7 with extra ranges (exp down to
// subnormal results, log of subnormals, log1p near -1 and up to 1e308, sin/cos up to 1.6e6 and
// within 1000 ulp of multiples of pi/2, erfc near 27.2, pow with |y log x| up to 745):
//   exp    [-700, 700]                                    0.69 ulp   (0.78)
//   log    (1e-300, 1e300) log-uniform, [0.5, 2], 1+-1e-6 0.84 ulp   (0.86)
//   log1p  (-0.999, 10), +-(1e-300, 1e-5)                 0.79 ulp   (0.87)
//   cbrt   +-(1e-300, 1e300) log-uniform                  0.67 ulp   (0.67)
//   sin    [-1e4, 1e4], [0, pi]                           0.77 ulp   (0.78)
//   cos    [-1e4, 1e4], [0, pi]                           0.76 ulp   (0.78)
//   pow    x in (1e-3, 1e3) log-uniform, y in (-10, 10)   0.68 ulp   (0.78)
//   erfc   [-6, 27] (results down to subnormal), [-1, 3]  0.87 ulp   (0.89)
// Special values: a NaN argument gives NaN (except pow(x, 0) = pow(1, y) = 1, as in C), overflow
// gives +inf and underflow 0 (subnormal results are rounded, not flushed); the domain and limits
// of each function are stated at its declaration.
//
// Cost on the development machine: 10 to 20 ns a call, erfc 50 ns, pow 110 ns (std:: 3 to 18 ns).
// These are meant for the few thousand calls of a run's setup and schedules, not for the
// per-pair laws.

namespace flexdem::pmath {

/// e^x. exp(x) = +inf for x > 709.78 (and x = +inf), 0 for x < -745.13 (and -inf).
double exp(double x);

/// Natural logarithm. log(+-0) = -inf, log(x < 0) = NaN, log(+inf) = +inf.
double log(double x);

/// log(1 + x), accurate for tiny x. log1p(-1) = -inf, log1p(x < -1) = NaN, log1p(+inf) = +inf.
double log1p(double x);

/// Cube root, for every x: cbrt(-x) = -cbrt(x), cbrt(+-0) = +-0, cbrt(+-inf) = +-inf.
double cbrt(double x);

/// x^y for x >= 0 (a negative base gives NaN, even for integer y; -0 counts as +0).
/// pow(x, 0) = 1 and pow(1, y) = 1 for every x, y (NaN too); pow(0, y > 0) = 0,
/// pow(0, y < 0) = +inf; pow(+inf, y) = +inf for y > 0, 0 for y < 0; overflow +inf, underflow 0.
/// y = 1, 2 and 0.5 give x, x*x and sqrt(x), correctly rounded.
double pow(double x, double y);

/// Sine and cosine for |x| < 1.6e6 (2^20 pi/2, where the three-part reduction by pi/2 is exact
/// enough; our use is arguments in [0, pi]). Larger |x|, and +-inf, give NaN.
double sin(double x);
double cos(double x);

/// Complementary error function 1 - erf(x), for every x: erfc(x) = 2 for x < -6 (where the
/// difference rounds away), 0 for x > 27.23 (underflow), erfc(+-inf) = 0, 2.
double erfc(double x);

}  // namespace flexdem::pmath
