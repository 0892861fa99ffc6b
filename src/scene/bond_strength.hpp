#pragma once
// Bond strengths (spec §8): what a config's [strength] table describes (app/strength_config.hpp
// reads it) and the per-bond draws.
//
// A bond's normal strength sigma_c and shear strength tau_c are columns of the bond law
// (laws/parallel_bond.hpp). They are a constant, or drawn per bond from
//   - a normal distribution with mean sigma_c (tau_c) and standard deviation cv times the mean,
//     truncated to positive values (a non-positive draw is drawn again), or
//   - a two-parameter Weibull distribution with modulus m and scale sigma_0 = sigma_c (tau_c):
//     P(strength <= s) = 1 - exp(-(s/sigma_0)^m).
// sigma_c and tau_c are drawn independently. Each draw is a function of (seed, id_i, id_j) alone
// (a counter-based hash, no generator state), so it does not depend on the bond order, the
// thread count or which other bonds exist, and it uses only the portable elementary functions
// (core/portable_math.hpp), so it is the same on every machine.
#include <cstdint>
#include <string>

#include "core/bonds.hpp"

namespace flexdem {

struct StrengthSpec {
  enum class Distribution { none, constant, normal, weibull, file };
  Distribution distribution = Distribution::none;
  double sigma_c_Pa = 0;  // constant value; mean (normal); scale sigma_0 (Weibull)
  double tau_c_Pa = 0;    // likewise for the shear strength
  double cv = 0;          // normal: standard deviation / mean
  double weibull_m = 0;   // Weibull modulus
  /// True when bonds can break (every distribution but none).
  bool failure() const { return distribution != Distribution::none; }
};

/// Name of the distribution as the config spells it.
std::string to_string(StrengthSpec::Distribution d);

/// Sets every bond's sigma_c and tau_c (laws::ParallelBond columns) from `spec`: +inf for none,
/// left as they are for file.
void assign_strengths(const StrengthSpec& spec, std::uint64_t seed, Bonds& b);

/// The uniform number in (0, 1) of draw `counter` of stream `stream` for the pair (id_i, id_j)
/// (exposed for tests).
double strength_uniform(std::uint64_t seed, std::int64_t id_i, std::int64_t id_j,
                        std::uint32_t stream, std::uint32_t counter);

}  // namespace flexdem
