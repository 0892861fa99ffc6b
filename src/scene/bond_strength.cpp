#include "scene/bond_strength.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

#include "core/errors.hpp"
#include "core/portable_math.hpp"

namespace flexdem {

std::string to_string(StrengthSpec::Distribution d) {
  switch (d) {
    case StrengthSpec::Distribution::none: return "none";
    case StrengthSpec::Distribution::constant: return "constant";
    case StrengthSpec::Distribution::normal: return "normal";
    case StrengthSpec::Distribution::weibull: return "weibull";
    case StrengthSpec::Distribution::file: return "file";
  }
  return "?";
}

namespace {
// SplitMix64's finaliser (Steele, Lea, Flood 2014): a bijection of 64-bit words whose output
// bits each depend on every input bit.
inline std::uint64_t mix(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}
}  // namespace

double strength_uniform(std::uint64_t seed, std::int64_t id_i, std::int64_t id_j,
                        std::uint32_t stream, std::uint32_t counter) {
  std::uint64_t h = mix(seed ^ 0x5eed5eed5eed5eedull);
  h = mix(h ^ static_cast<std::uint64_t>(id_i));
  h = mix(h ^ static_cast<std::uint64_t>(id_j));
  h = mix(h ^ ((std::uint64_t{stream} << 32) | counter));
  // 53 random bits, centred in their interval: strictly inside (0, 1).
  return (static_cast<double>(h >> 11) + 0.5) * 0x1.0p-53;
}

namespace {

// Draw of one strength of bond (id_i, id_j); stream 0 is sigma_c, 1 is tau_c.
double draw(const StrengthSpec& s, double scale, std::uint64_t seed, std::int64_t id_i,
            std::int64_t id_j, std::uint32_t stream) {
  using D = StrengthSpec::Distribution;
  switch (s.distribution) {
    case D::constant: return scale;
    case D::normal: {
      // Box–Muller from two uniforms per attempt; a non-positive value is drawn again, which
      // samples the normal distribution truncated to (0, inf).
      for (std::uint32_t attempt = 0; attempt < 1000; ++attempt) {
        const double u1 = strength_uniform(seed, id_i, id_j, stream, 2 * attempt);
        const double u2 = strength_uniform(seed, id_i, id_j, stream, 2 * attempt + 1);
        const double z =
            std::sqrt(-2.0 * pmath::log(u1)) * pmath::cos(2.0 * std::numbers::pi * u2);
        const double v = scale * (1.0 + s.cv * z);
        if (v > 0) return v;
      }
      throw InputError(fmt::format("strength.cv = {:g}: 1000 draws in a row were not positive; "
                                   "the spread is far too large for a strength",
                                   s.cv));
    }
    case D::weibull: {
      // Inverse of the distribution function: s = sigma_0 (-ln U)^(1/m) (U and 1 - U are alike).
      const double u = strength_uniform(seed, id_i, id_j, stream, 0);
      return scale * pmath::pow(-pmath::log(u), 1.0 / s.weibull_m);
    }
    case D::none:
    case D::file: break;
  }
  return scale;
}

}  // namespace

void assign_strengths(const StrengthSpec& s, std::uint64_t seed, Bonds& b) {
  using L = Bonds::Law;
  using D = StrengthSpec::Distribution;
  if (s.distribution == D::file) return;
  constexpr double inf = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (s.distribution == D::none) {
      b.col[L::col_sigma_c][k] = b.col[L::col_tau_c][k] = inf;
      continue;
    }
    b.col[L::col_sigma_c][k] = draw(s, s.sigma_c_Pa, seed, b.id_i[k], b.id_j[k], 0);
    b.col[L::col_tau_c][k] = draw(s, s.tau_c_Pa, seed, b.id_i[k], b.id_j[k], 1);
  }
}

}  // namespace flexdem
