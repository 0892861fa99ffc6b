// Portable elementary functions (core/portable_math.hpp): accuracy against the long double libm
// functions (64-bit mantissa, far more accurate than double, so their error is negligible here),
// special values, and a golden hash of the result bits that must be the same on every machine.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <initializer_list>
#include <limits>

#include "core/portable_math.hpp"

namespace {

namespace pm = flexdem::pmath;

/// splitmix64: a fixed, platform-independent stream of 64-bit integers.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1): 53 random bits times 2^-53, exact.
  double unit() { return static_cast<double>(next() >> 11) * 0x1p-53; }
  /// Uniform in [a, b) (one correctly rounded multiply and add: the same on every machine).
  double uniform(double a, double b) { return a + (b - a) * unit(); }
  /// Log-uniform in [a, b), a > 0.
  double log_uniform(double a, double b) {
    return static_cast<double>(
        std::exp(std::log(static_cast<long double>(a)) +
                 (std::log(static_cast<long double>(b)) - std::log(static_cast<long double>(a))) *
                     static_cast<long double>(unit())));
  }

 private:
  std::uint64_t state_;
};

/// |got - ref| in units of the spacing of doubles in ref's binade (2^-1074 below 2^-1022).
double ulp_error(double got, long double ref) {
  if (std::isnan(ref)) return std::isnan(got) ? 0.0 : std::numeric_limits<double>::infinity();
  const long double mag = std::fabs(ref);
  int e = 0;
  std::frexp(mag, &e);  // mag in [2^(e-1), 2^e)
  const long double ulp = std::ldexp(1.0L, std::max(e - 53, -1074));
  return static_cast<double>(std::fabs(static_cast<long double>(got) - ref) / ulp);
}

constexpr int kSamples = 1000000;

/// Largest ulp error of f against ref over kSamples arguments from gen; prints the worst case.
template <class F, class R, class G>
double max_ulp(const char* name, F f, R ref, G gen) {
  double worst = 0.0, worst_x = 0.0;
  for (int i = 0; i < kSamples; ++i) {
    const double x = gen();
    const double e = ulp_error(f(x), ref(static_cast<long double>(x)));
    if (!(e <= worst)) {
      worst = e;
      worst_x = x;
    }
  }
  std::printf("%-34s max %.3f ulp at x = %.17g\n", name, worst, worst_x);
  return worst;
}

TEST(PortableMath, exp_is_within_one_ulp_over_its_range) {
  Rng rng(1);
  EXPECT_LE(max_ulp(
                "exp [-700, 700]", [](double x) { return pm::exp(x); },
                [](long double x) { return std::exp(x); }, [&] { return rng.uniform(-700, 700); }),
            1.0);
  EXPECT_LE(max_ulp(
                "exp [-1, 1]", [](double x) { return pm::exp(x); },
                [](long double x) { return std::exp(x); }, [&] { return rng.uniform(-1, 1); }),
            1.0);
}

TEST(PortableMath, log_is_within_one_ulp_over_its_range) {
  Rng rng(2);
  const auto f = [](double x) { return pm::log(x); };
  const auto ref = [](long double x) { return std::log(x); };
  EXPECT_LE(max_ulp("log (1e-300, 1e300) log-uniform", f, ref,
                    [&] { return rng.log_uniform(1e-300, 1e300); }),
            1.0);
  EXPECT_LE(max_ulp("log [0.5, 2]", f, ref, [&] { return rng.uniform(0.5, 2.0); }), 1.0);
  EXPECT_LE(max_ulp("log 1 +- 1e-6", f, ref, [&] { return rng.uniform(1.0 - 1e-6, 1.0 + 1e-6); }),
            1.0);
}

TEST(PortableMath, log1p_is_within_one_ulp_over_its_range) {
  Rng rng(3);
  const auto f = [](double x) { return pm::log1p(x); };
  const auto ref = [](long double x) { return std::log1p(x); };
  EXPECT_LE(max_ulp("log1p (-0.999, 10)", f, ref, [&] { return rng.uniform(-0.999, 10.0); }), 1.0);
  EXPECT_LE(max_ulp("log1p +-(1e-300, 1e-5) log-uniform", f, ref,
                    [&] {
                      const double x = rng.log_uniform(1e-300, 1e-5);
                      return rng.unit() < 0.5 ? -x : x;
                    }),
            1.0);
}

TEST(PortableMath, cbrt_is_within_one_ulp_over_its_range) {
  Rng rng(4);
  EXPECT_LE(max_ulp(
                "cbrt +-(1e-300, 1e300) log-uniform", [](double x) { return pm::cbrt(x); },
                [](long double x) { return std::cbrt(x); },
                [&] {
                  const double x = rng.log_uniform(1e-300, 1e300);
                  return rng.unit() < 0.5 ? -x : x;
                }),
            1.0);
}

TEST(PortableMath, sin_and_cos_are_within_one_ulp_over_their_range) {
  Rng rng(5);
  const auto s = [](double x) { return pm::sin(x); };
  const auto sref = [](long double x) { return std::sin(x); };
  const auto c = [](double x) { return pm::cos(x); };
  const auto cref = [](long double x) { return std::cos(x); };
  const double pi = 3.141592653589793;
  EXPECT_LE(max_ulp("sin [-1e4, 1e4]", s, sref, [&] { return rng.uniform(-1e4, 1e4); }), 1.0);
  EXPECT_LE(max_ulp("sin [0, pi]", s, sref, [&] { return rng.uniform(0.0, pi); }), 1.0);
  EXPECT_LE(max_ulp("cos [-1e4, 1e4]", c, cref, [&] { return rng.uniform(-1e4, 1e4); }), 1.0);
  EXPECT_LE(max_ulp("cos [0, pi]", c, cref, [&] { return rng.uniform(0.0, pi); }), 1.0);
}

TEST(PortableMath, pow_is_within_two_ulp_over_its_range) {
  Rng rng(6);
  double worst = 0.0, worst_x = 0.0, worst_y = 0.0;
  for (int i = 0; i < kSamples; ++i) {
    const double x = rng.log_uniform(1e-3, 1e3);
    const double y = rng.uniform(-10.0, 10.0);
    const double e = ulp_error(pm::pow(x, y),
                               std::pow(static_cast<long double>(x), static_cast<long double>(y)));
    if (!(e <= worst)) {
      worst = e;
      worst_x = x;
      worst_y = y;
    }
  }
  std::printf("%-34s max %.3f ulp at x = %.17g, y = %.17g\n", "pow x (1e-3, 1e3), y (-10, 10)",
              worst, worst_x, worst_y);
  EXPECT_LE(worst, 2.0);
}

TEST(PortableMath, erfc_is_within_two_ulp_over_its_range) {
  Rng rng(7);
  const auto f = [](double x) { return pm::erfc(x); };
  const auto ref = [](long double x) { return std::erfc(x); };
  EXPECT_LE(max_ulp("erfc [-6, 27]", f, ref, [&] { return rng.uniform(-6.0, 27.0); }), 2.0);
  EXPECT_LE(max_ulp("erfc [-1, 3]", f, ref, [&] { return rng.uniform(-1.0, 3.0); }), 2.0);
}

TEST(PortableMath, special_values_follow_ieee_conventions) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  constexpr double tiny = std::numeric_limits<double>::denorm_min();
  for (const auto f : {pm::exp, pm::log, pm::log1p, pm::cbrt, pm::sin, pm::cos, pm::erfc})
    EXPECT_TRUE(std::isnan(f(nan)));
  EXPECT_TRUE(std::isnan(pm::pow(nan, 2.0)));
  EXPECT_TRUE(std::isnan(pm::pow(2.0, nan)));

  EXPECT_EQ(pm::exp(0.0), 1.0);
  EXPECT_EQ(pm::exp(710.0), inf);
  EXPECT_EQ(pm::exp(inf), inf);
  EXPECT_EQ(pm::exp(-746.0), 0.0);
  EXPECT_EQ(pm::exp(-inf), 0.0);
  EXPECT_EQ(pm::exp(-745.0), 4.9406564584124654e-324);  // rounds to the smallest subnormal
  EXPECT_EQ(pm::exp(709.0), static_cast<double>(std::exp(709.0L)));

  EXPECT_EQ(pm::log(1.0), 0.0);
  EXPECT_EQ(pm::log(0.0), -inf);
  EXPECT_EQ(pm::log(-0.0), -inf);
  EXPECT_TRUE(std::isnan(pm::log(-1.0)));
  EXPECT_EQ(pm::log(inf), inf);
  EXPECT_LE(ulp_error(pm::log(tiny), std::log(static_cast<long double>(tiny))), 1.0);

  EXPECT_EQ(pm::log1p(0.0), 0.0);
  EXPECT_TRUE(std::signbit(pm::log1p(-0.0)));
  EXPECT_EQ(pm::log1p(-1.0), -inf);
  EXPECT_TRUE(std::isnan(pm::log1p(-2.0)));
  EXPECT_EQ(pm::log1p(inf), inf);
  EXPECT_EQ(pm::log1p(tiny), tiny);
  EXPECT_LE(ulp_error(pm::log1p(1e300), std::log1p(1e300L)), 1.0);

  EXPECT_EQ(pm::cbrt(27.0), 3.0);
  EXPECT_EQ(pm::cbrt(-8.0), -2.0);
  EXPECT_TRUE(std::signbit(pm::cbrt(-0.0)));
  EXPECT_EQ(pm::cbrt(inf), inf);
  EXPECT_EQ(pm::cbrt(-inf), -inf);
  EXPECT_LE(ulp_error(pm::cbrt(tiny), std::cbrt(static_cast<long double>(tiny))), 1.0);

  EXPECT_EQ(pm::pow(nan, 0.0), 1.0);
  EXPECT_EQ(pm::pow(1.0, nan), 1.0);
  EXPECT_EQ(pm::pow(0.0, 2.5), 0.0);
  EXPECT_EQ(pm::pow(0.0, -2.5), inf);
  EXPECT_EQ(pm::pow(inf, 0.5), inf);
  EXPECT_EQ(pm::pow(inf, -0.5), 0.0);
  EXPECT_EQ(pm::pow(2.0, inf), inf);
  EXPECT_EQ(pm::pow(0.5, inf), 0.0);
  EXPECT_EQ(pm::pow(2.0, -inf), 0.0);
  EXPECT_EQ(pm::pow(10.0, 400.0), inf);
  EXPECT_EQ(pm::pow(10.0, -400.0), 0.0);
  EXPECT_TRUE(std::isnan(pm::pow(-2.0, 3.0)));
  EXPECT_EQ(pm::pow(3.0, 2.0), 9.0);
  EXPECT_EQ(pm::pow(2.0, 0.5), std::sqrt(2.0));
  EXPECT_EQ(pm::pow(2.0, 10.0), 1024.0);
  EXPECT_EQ(pm::pow(2.0, -1074.0), tiny);
  EXPECT_LE(ulp_error(pm::pow(tiny, 0.25), std::pow(static_cast<long double>(tiny), 0.25L)), 1.0);

  EXPECT_EQ(pm::sin(0.0), 0.0);
  EXPECT_TRUE(std::signbit(pm::sin(-0.0)));
  EXPECT_EQ(pm::cos(0.0), 1.0);
  EXPECT_EQ(pm::sin(tiny), tiny);
  EXPECT_TRUE(std::isnan(pm::sin(inf)));
  EXPECT_TRUE(std::isnan(pm::cos(-inf)));
  EXPECT_TRUE(std::isnan(pm::cos(2e6)));  // beyond the documented range
  EXPECT_LE(ulp_error(pm::cos(1.6e6), std::cos(1.6e6L)), 1.0);

  EXPECT_EQ(pm::erfc(0.0), 1.0);
  EXPECT_EQ(pm::erfc(-inf), 2.0);
  EXPECT_EQ(pm::erfc(-7.0), 2.0);
  EXPECT_EQ(pm::erfc(inf), 0.0);
  EXPECT_EQ(pm::erfc(28.0), 0.0);
  EXPECT_GT(pm::erfc(27.2), 0.0);  // subnormal, not flushed
  EXPECT_LE(ulp_error(pm::erfc(27.2), std::erfc(27.2L)), 1.0);
}

/// FNV-1a over the bits of f(x, u) for 10^4 arguments x uniform in [a, b) and u in [0, 1), from a
/// fixed seed.
template <class F>
std::uint64_t result_hash(F f, double a, double b) {
  Rng rng(8);
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (int i = 0; i < 10000; ++i) {
    const double x = rng.uniform(a, b);
    const std::uint64_t bits = std::bit_cast<std::uint64_t>(f(x, rng.unit()));
    for (int byte = 0; byte < 8; ++byte) {
      h ^= (bits >> (8 * byte)) & 0xff;
      h *= 0x100000001b3ULL;
    }
  }
  return h;
}

// The functions use only correctly rounded IEEE operations, so these hashes are the same on
// every x86-64 machine and under every build preset (-march=native or not, any vector width,
// Debug or Release). A changed constant means a changed algorithm, or an FMA contraction that
// slipped in (-ffp-contract=off missing from the build): record a new constant only for the
// former. The arguments come from exact or correctly rounded arithmetic only.
TEST(PortableMath, result_bits_match_the_recorded_golden_hashes) {
  const double pi = 3.141592653589793;
  const auto hash1 = [](double (*f)(double), double a, double b) {
    return result_hash([f](double x, double) { return f(x); }, a, b);
  };
  EXPECT_EQ(hash1(pm::exp, -700, 700), 0x1a3b2a4af6fd2b27ULL);
  EXPECT_EQ(hash1(pm::log, 1e-6, 1e6), 0x363ae34ed5b67870ULL);
  EXPECT_EQ(hash1(pm::log1p, -0.999, 10), 0xfb8f23ecdc9b430fULL);
  EXPECT_EQ(hash1(pm::cbrt, -1e6, 1e6), 0x65e2ef3b2787cf94ULL);
  EXPECT_EQ(hash1(pm::sin, -1e4, 1e4), 0x4be549776b81cc9fULL);
  EXPECT_EQ(hash1(pm::cos, 0, pi), 0x8fdfc38f26402e13ULL);
  EXPECT_EQ(hash1(pm::erfc, -6, 27), 0x5e6cd28917d671b5ULL);
  EXPECT_EQ(result_hash([](double x, double u) { return pm::pow(x, -10 + 20 * u); }, 1e-3, 1e3),
            0x06d7ae49d7eb5d88ULL);
}

}  // namespace
