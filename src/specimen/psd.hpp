#pragma once
// Particle size distribution (PSD) of a specimen (spec §4.1): the input is a MASS (volume)
// distribution, either log-normal by d50,3 and spread or a table of the cumulative mass fraction
// Q3(d); diameters are drawn by NUMBER from the corresponding number distribution q0, can be
// rescaled to a target solid volume, and mass/number quantiles (d10,3, d50,3, d90,3) are computed
// from drawn diameters. All lengths in m.
#include <cstddef>
#include <random>
#include <string>
#include <vector>

namespace flexdem::specimen {

struct PsdSpec {
  std::string kind = "lognormal";  // "lognormal" | "table"
  // lognormal: log-normal in the MASS (volume) distribution q3: ln d ~ N(ln d50_3, sigma_ln) by
  // mass.
  double d50_3_m = 31e-6;
  double sigma_ln = 0.1;
  double truncate_sigma = 2.5;  // truncation of the mass distribution at ln d50_3 +- t*sigma
                                // (0 = none)
  // table: cumulative mass fraction Q3 at diameters d (strictly increasing d > 0, non-decreasing
  // Q3 from 0 at the first point to 1 at the last). Q3 is linear in d between the points.
  std::vector<double> table_d_m, table_Q3;
  double d_min_m = 0, d_max_m = 0;  // optional extra truncation for either kind (0 = none)
};

/// Checks the spec. Throws std::invalid_argument with a message that names the problem and the
/// offending entry, e.g. "psd.table: Q3 is not monotone: Q3[3] = 0.4 < Q3[2] = 0.5". Checked:
/// unknown kind; lognormal: d50_3_m <= 0, sigma_ln <= 0, truncate_sigma < 0; table: fewer than 2
/// points, sizes differ, non-finite entries, d <= 0, d not strictly increasing, Q3 not monotone,
/// first Q3 != 0, last Q3 != 1; both: d_min_m/d_max_m negative or d_max_m <= d_min_m, and a
/// truncation that removes all of the mass.
void validate(const PsdSpec&);

/// Draws n diameters by NUMBER, i.e. from the number distribution q0 that corresponds to the mass
/// distribution (q0 ∝ q3 / d^3):
/// - lognormal: q0 is log-normal with median d50_3 exp(-3 sigma^2) and the same sigma, truncated
///   at the same diameter bounds as the mass distribution (inverse-CDF sampling of the truncated
///   normal in ln d, so no draw is rejected);
/// - table: within a table interval the mass density is constant, so the number density is
///   proportional to d^-3; an interval is chosen by its number weight, then d by the inverse CDF
///   of d^-3 on it.
/// Validates the spec first. Deterministic for a given rng state and independent of the standard
/// library's distribution implementations (uniforms are built from the raw 64-bit draws).
std::vector<double> draw_diameters(const PsdSpec&, std::size_t n, std::mt19937_64& rng);

/// Multiplies all diameters by one factor so that sum(pi/6 d^3) == volume_m3 (to rounding).
/// Returns the factor. Throws std::invalid_argument for an empty list, non-positive or
/// non-finite diameters or a non-positive volume.
double rescale_to_solid_volume(std::vector<double>& d, double volume_m3);

/// Mass-weighted quantile: the diameter below which a fraction q of the total particle volume
/// lies. The diameters are sorted, particle i (volume v_i) is placed at the cumulative fraction
/// (v_0 + ... + v_{i-1} + v_i / 2) / V (the middle of its own share), and the quantile is
/// linearly interpolated between these points (clamped to the smallest/largest diameter outside
/// them). d10,3, d50,3, d90,3 are mass_quantile(d, 0.1 / 0.5 / 0.9). Throws
/// std::invalid_argument for an empty list, q outside [0, 1] or non-positive diameters.
double mass_quantile(std::vector<double> d, double q);

/// Number-weighted quantile with the same convention (particle i of n at (i + 1/2) / n).
double number_quantile(std::vector<double> d, double q);

/// Theoretical cumulative mass fraction Q3(d) of the spec after all truncation (0 below the
/// lower bound, 1 above the upper one). For tests and reports.
double theoretical_Q3(const PsdSpec&, double d_m);

/// Theoretical d50,3 of the spec after truncation: the d where theoretical_Q3 = 1/2. For the
/// truncated log-normal symmetric in ln d (no d_min/d_max inside the ±t sigma window) it is
/// d50_3_m itself.
double theoretical_d50_3(const PsdSpec&);

}  // namespace flexdem::specimen
