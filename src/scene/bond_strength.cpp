#include "scene/bond_strength.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

#include "core/errors.hpp"
#include "core/portable_math.hpp"

namespace flexdem {

void add_strength_keys(cfg::Schema& s) {
  using cfg::Dim;
  s.table("strength",
          "Bond strengths and failure (spec §8). A bond breaks when its largest normal stress "
          "T/A + |Ms| rb/I_b reaches sigma_c or its largest shear stress |Fs|/A + |Mn| rb/J "
          "reaches tau_c; the pair is then an ordinary Hertz–Mindlin contact (docs/failure.md).");
  s.string("strength.distribution").def("none")
      .choices({"none", "constant", "normal", "weibull", "file"})
      .doc("\"none\": bonds never break (the default; every earlier result stays as it was). "
           "\"constant\": every bond has sigma_c and tau_c. \"normal\": drawn per bond, mean "
           "sigma_c (tau_c), standard deviation strength.cv times the mean, truncated to "
           "positive values. \"weibull\": drawn per bond, modulus strength.weibull_m, scale "
           "sigma_c (tau_c). \"file\": the strengths stored in the specimen file.");
  s.real("strength.sigma_c", Dim::pressure).gt(0)
      .doc("Normal (tensile) strength: the value, the mean (normal) or the scale sigma_0 "
           "(weibull). Required unless the distribution is none or file.");
  s.real("strength.tau_c", Dim::pressure).gt(0)
      .doc("Shear strength, as sigma_c. Required unless the distribution is none or file.");
  s.real("strength.cv", Dim::none).def(0.1).ge(0)
      .doc("Normal distribution: standard deviation divided by the mean.");
  s.real("strength.weibull_m", Dim::none).gt(0)
      .doc("Weibull distribution: the modulus m. Required for distribution = \"weibull\".");
  s.integer("strength.seed").def(1).ge(0)
      .doc("Seed of the per-bond draws; the same seed gives the same strengths bit for bit.");
}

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

StrengthSpec read_strength(const cfg::Config& c) {
  StrengthSpec s;
  const std::string d = c.string("strength.distribution");
  using D = StrengthSpec::Distribution;
  s.distribution = d == "constant" ? D::constant
                   : d == "normal" ? D::normal
                   : d == "weibull" ? D::weibull
                   : d == "file"    ? D::file
                                    : D::none;
  if (s.distribution == D::none || s.distribution == D::file) return s;
  for (const char* key : {"strength.sigma_c", "strength.tau_c"})
    if (!c.present(key))
      throw cfg::ConfigError(fmt::format("{}: key '{}' [Pa] is required when "
                                         "strength.distribution = \"{}\"",
                                         c.source_name(), key, d));
  s.sigma_c_Pa = c.real("strength.sigma_c");
  s.tau_c_Pa = c.real("strength.tau_c");
  s.cv = c.real("strength.cv");
  if (s.distribution == D::weibull) {
    if (!c.present("strength.weibull_m"))
      throw cfg::ConfigError(fmt::format("{}: key 'strength.weibull_m' is required when "
                                         "strength.distribution = \"weibull\"",
                                         c.source_name()));
    s.weibull_m = c.real("strength.weibull_m");
  }
  return s;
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
