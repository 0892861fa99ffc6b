// Particle size distribution (spec §4.1): diameters drawn by number reproduce the requested MASS
// distribution (log-normal d50,3 and table Q3), truncation bounds hold, rescaling hits the solid
// volume, draws are reproducible, and every bad input is rejected with a message naming it.
#include "specimen/psd.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace flexdem::specimen {
namespace {

constexpr std::size_t kN = 10000;

PsdSpec lognormal(double d50, double sigma, double t = 2.5) {
  PsdSpec s;
  s.kind = "lognormal";
  s.d50_3_m = d50;
  s.sigma_ln = sigma;
  s.truncate_sigma = t;
  return s;
}

PsdSpec table() {
  PsdSpec s;
  s.kind = "table";
  s.table_d_m = {20e-6, 28e-6, 36e-6, 44e-6, 52e-6, 60e-6};
  s.table_Q3 = {0.0, 0.1, 0.35, 0.7, 0.92, 1.0};
  return s;
}

std::vector<double> draw(const PsdSpec& s, std::uint64_t seed, std::size_t n = kN) {
  std::mt19937_64 rng(seed);
  return draw_diameters(s, n, rng);
}

/// Sampled mass fraction below `dk` and its standard error. The estimate is the ratio
/// F^ = sum_i v_i 1[d_i < dk] / sum_i v_i of two sums over N independent draws. Its large-N
/// standard error (delta method for a ratio estimator) is
///   se = sqrt( sum_i v_i^2 (1[d_i < dk] - F)^2 ) / sum_i v_i,
/// the mass-weighted version of the binomial sqrt(F (1 - F) / N): with equal weights it reduces
/// to exactly that. Here F is the theoretical fraction. A tolerance of 4 se makes a false
/// failure about a 1-in-16000 event per check for a random seed; the seeds are fixed anyway, so
/// the tests are deterministic. se = 0 where F is 0 or 1 (every draw on one side), and then the
/// estimate must be exact.
struct MassFraction {
  double value, se;
};
MassFraction mass_fraction_below(const std::vector<double>& d, double dk, double F) {
  double below = 0, total = 0, var = 0;
  for (double x : d) {
    const double v = x * x * x;
    const double ind = x < dk ? 1.0 : 0.0;
    below += v * ind;
    total += v;
    var += v * v * (ind - F) * (ind - F);
  }
  return {below / total, std::sqrt(var) / total};
}

double solid_volume(const std::vector<double>& d) {
  double v = 0;
  for (double x : d) v += std::numbers::pi / 6 * x * x * x;
  return v;
}

/// Runs validate and returns the message, or "" when nothing is thrown.
std::string error_of(const PsdSpec& s) {
  try {
    validate(s);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// ---- log-normal ----

TEST(Psd, lognormal_sigma_0_1_mass_median_within_2_percent_for_several_seeds) {
  const PsdSpec s = lognormal(31e-6, 0.1);
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u}) {
    const double d50 = mass_quantile(draw(s, seed), 0.5);
    EXPECT_NEAR(d50 / 31e-6, 1.0, 0.02) << "seed " << seed;
  }
}

TEST(Psd, lognormal_sigma_0_3_mass_median_within_2_percent_for_several_seeds) {
  const PsdSpec s = lognormal(31e-6, 0.3);
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u}) {
    const double d50 = mass_quantile(draw(s, seed), 0.5);
    EXPECT_NEAR(d50 / 31e-6, 1.0, 0.02) << "seed " << seed;
  }
}

TEST(Psd, lognormal_number_median_is_d50_3_times_exp_minus_3_sigma_squared) {
  // Untruncated, so the number distribution is exactly log-normal with that median. The
  // standard error of a sample median is sigma sqrt(pi / 2) / sqrt(N) = 0.38 % in ln d here.
  const PsdSpec s = lognormal(31e-6, 0.3, 0.0);
  const double expected = 31e-6 * std::exp(-3 * 0.3 * 0.3);
  for (std::uint64_t seed : {7u, 8u, 9u})
    EXPECT_NEAR(number_quantile(draw(s, seed), 0.5) / expected, 1.0, 0.02) << "seed " << seed;
}

TEST(Psd, lognormal_sampled_mass_fractions_match_theoretical_Q3) {
  const PsdSpec s = lognormal(31e-6, 0.3);
  const std::vector<double> d = draw(s, 11);
  for (double z : {-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0}) {
    const double dk = 31e-6 * std::exp(0.3 * z);
    const double F = theoretical_Q3(s, dk);
    const MassFraction m = mass_fraction_below(d, dk, F);
    EXPECT_NEAR(m.value, F, 4 * m.se + 1e-12) << "at z = " << z;
  }
}

TEST(Psd, lognormal_symmetric_truncation_keeps_theoretical_d50_3) {
  EXPECT_NEAR(theoretical_d50_3(lognormal(31e-6, 0.1)), 31e-6, 1e-15);
  EXPECT_NEAR(theoretical_d50_3(lognormal(31e-6, 0.3)), 31e-6, 1e-15);
  // An extra one-sided bound moves it down: Q3 = 1/2 of the renormalised window.
  PsdSpec s = lognormal(31e-6, 0.3);
  s.d_max_m = 31e-6;
  EXPECT_LT(theoretical_d50_3(s), 31e-6);
  EXPECT_NEAR(theoretical_Q3(s, theoretical_d50_3(s)), 0.5, 1e-12);
}

TEST(Psd, lognormal_draws_stay_within_truncation_bounds) {
  const PsdSpec s = lognormal(31e-6, 0.3, 2.0);
  const double lo = 31e-6 * std::exp(-0.6), hi = 31e-6 * std::exp(0.6);
  const std::vector<double> d = draw(s, 3, 50000);
  const auto [mn, mx] = std::minmax_element(d.begin(), d.end());
  EXPECT_GE(*mn, lo);
  EXPECT_LE(*mx, hi);
  // The draws reach close to both bounds (the window is sampled as a whole).
  EXPECT_LT(*mn, lo * 1.01);
  EXPECT_GT(*mx, hi * 0.99);
}

TEST(Psd, lognormal_draws_respect_extra_d_min_and_d_max) {
  PsdSpec s = lognormal(31e-6, 0.3, 0.0);
  s.d_min_m = 25e-6;
  s.d_max_m = 33e-6;
  const std::vector<double> d = draw(s, 4);
  for (double x : d) {
    ASSERT_GE(x, 25e-6);
    ASSERT_LE(x, 33e-6);
  }
  // And the mass distribution inside the window is the renormalised one.
  for (double dk : {27e-6, 29e-6, 31e-6}) {
    const double F = theoretical_Q3(s, dk);
    const MassFraction m = mass_fraction_below(d, dk, F);
    EXPECT_NEAR(m.value, F, 4 * m.se) << "at d = " << dk;
  }
}

TEST(Psd, lognormal_window_far_in_the_upper_tail_is_still_sampled) {
  // 6 to 7 sigma above the mass median: the number distribution's window is 6.3+ sigma out.
  PsdSpec s = lognormal(31e-6, 0.1, 0.0);
  s.d_min_m = 31e-6 * std::exp(0.6);
  s.d_max_m = 31e-6 * std::exp(0.7);
  for (double x : draw(s, 5, 1000)) {
    ASSERT_GE(x, s.d_min_m);
    ASSERT_LE(x, s.d_max_m);
  }
}

TEST(Psd, default_spec_rescaled_to_reference_volume_gives_d50_3_about_31_7_um) {
  // Spec §4.1: N = 9500, solid volume 0.151 mm^3 (volume-equivalent mean diameter 31.2 µm);
  // the default log-normal rescaled to it gives d50,3 ≈ 31.2 µm * exp(1.5 sigma^2) ≈ 31.7 µm.
  std::vector<double> d = draw(PsdSpec{}, 1, 9500);
  rescale_to_solid_volume(d, 0.151e-9);
  EXPECT_NEAR(mass_quantile(d, 0.5), 31.7e-6, 0.01 * 31.7e-6);
}

// ---- table ----

TEST(Psd, table_sampled_mass_fraction_below_each_table_diameter_within_sampling_tolerance) {
  const PsdSpec s = table();
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const std::vector<double> d = draw(s, seed);
    for (std::size_t k = 0; k < s.table_d_m.size(); ++k) {
      const MassFraction m = mass_fraction_below(d, s.table_d_m[k], s.table_Q3[k]);
      EXPECT_NEAR(m.value, s.table_Q3[k], 4 * m.se + 1e-12)
          << "seed " << seed << ", table point " << k;
    }
  }
}

TEST(Psd, table_mass_is_uniform_in_d_within_an_interval) {
  // Q3 is linear between points: halfway through 36..44 µm, Q3 = (0.35 + 0.7) / 2.
  const PsdSpec s = table();
  EXPECT_NEAR(theoretical_Q3(s, 40e-6), 0.525, 1e-12);
  const std::vector<double> d = draw(s, 21);
  const MassFraction m = mass_fraction_below(d, 40e-6, 0.525);
  EXPECT_NEAR(m.value, 0.525, 4 * m.se);
}

TEST(Psd, table_mass_median_matches_theoretical_d50_3) {
  const PsdSpec s = table();
  const double d50 = theoretical_d50_3(s);
  EXPECT_NEAR(d50, 36e-6 + (0.5 - 0.35) / 0.35 * 8e-6, 1e-15);
  EXPECT_NEAR(mass_quantile(draw(s, 9), 0.5) / d50, 1.0, 0.02);
}

TEST(Psd, table_draws_stay_within_table_and_extra_bounds) {
  PsdSpec s = table();
  for (double x : draw(s, 6)) {
    ASSERT_GE(x, 20e-6);
    ASSERT_LE(x, 60e-6);
  }
  s.d_min_m = 30e-6;
  s.d_max_m = 50e-6;
  const std::vector<double> d = draw(s, 6);
  for (double x : d) {
    ASSERT_GE(x, 30e-6);
    ASSERT_LE(x, 50e-6);
  }
  // Inside the window, the renormalised table is reproduced.
  for (double dk : {36e-6, 44e-6}) {
    const double F = theoretical_Q3(s, dk);
    const MassFraction m = mass_fraction_below(d, dk, F);
    EXPECT_NEAR(m.value, F, 4 * m.se) << "at d = " << dk;
  }
}

TEST(Psd, table_flat_stretches_get_no_particles) {
  PsdSpec s = table();
  s.table_Q3 = {0.0, 0.3, 0.3, 0.8, 0.8, 1.0};  // no mass in 28..36 and 44..52 µm
  for (double x : draw(s, 2)) {
    ASSERT_FALSE(x > 28e-6 && x < 36e-6) << x;
    ASSERT_FALSE(x > 44e-6 && x < 52e-6) << x;
  }
}

// ---- rescaling, quantiles, reproducibility ----

TEST(Psd, rescale_hits_target_solid_volume_to_1e_12) {
  for (const PsdSpec& s : {lognormal(31e-6, 0.1), lognormal(31e-6, 0.3), table()}) {
    std::vector<double> d = draw(s, 1, 9500);
    const std::vector<double> before = d;
    const double f = rescale_to_solid_volume(d, 0.151e-9);
    EXPECT_NEAR(solid_volume(d) / 0.151e-9, 1.0, 1e-12);
    for (std::size_t i = 0; i < d.size(); ++i)  // one common factor
      ASSERT_NEAR(d[i], before[i] * f, 1e-15 * d[i]);
  }
}

TEST(Psd, rescale_rejects_empty_and_nonpositive_input) {
  std::vector<double> none;
  EXPECT_THROW(rescale_to_solid_volume(none, 1e-9), std::invalid_argument);
  std::vector<double> d{1e-5, 0.0};
  EXPECT_THROW(rescale_to_solid_volume(d, 1e-9), std::invalid_argument);
  d = {1e-5};
  EXPECT_THROW(rescale_to_solid_volume(d, 0.0), std::invalid_argument);
}

TEST(Psd, same_seed_gives_identical_diameters_and_different_seed_differs) {
  for (const PsdSpec& s : {lognormal(31e-6, 0.1), table()}) {
    const std::vector<double> a = draw(s, 42), b = draw(s, 42), c = draw(s, 43);
    EXPECT_EQ(a, b);  // bit-identical
    EXPECT_NE(a, c);
    std::size_t same = 0;
    for (std::size_t i = 0; i < a.size(); ++i) same += a[i] == c[i];
    EXPECT_LT(same, a.size() / 100);
  }
}

TEST(Psd, draw_continues_from_the_rng_state) {
  // Two draws of n from one generator equal one draw of 2n: the state is the only input.
  std::mt19937_64 r1(5), r2(5);
  std::vector<double> a = draw_diameters(table(), 100, r1);
  const std::vector<double> a2 = draw_diameters(table(), 100, r1);
  a.insert(a.end(), a2.begin(), a2.end());
  EXPECT_EQ(a, draw_diameters(table(), 200, r2));
}

TEST(Psd, quantiles_of_hand_computed_samples) {
  // Equal diameters: every quantile is that diameter.
  EXPECT_DOUBLE_EQ(mass_quantile({3e-5, 3e-5, 3e-5}, 0.1), 3e-5);
  EXPECT_DOUBLE_EQ(number_quantile({3e-5, 3e-5, 3e-5}, 0.9), 3e-5);
  // Diameters 1 and 2 (any unit): volumes 1 and 8 of 9, so the points are at 0.5/9 and 5/9.
  const double q = (0.5 / 9 + 5.0 / 9) / 2;  // halfway between them
  EXPECT_NEAR(mass_quantile({2.0, 1.0}, q), 1.5, 1e-15);
  EXPECT_DOUBLE_EQ(mass_quantile({2.0, 1.0}, 0.01), 1.0);  // clamped below the first point
  EXPECT_DOUBLE_EQ(mass_quantile({2.0, 1.0}, 0.99), 2.0);
  // By number the points are at 1/4 and 3/4.
  EXPECT_DOUBLE_EQ(number_quantile({2.0, 1.0}, 0.5), 1.5);
  EXPECT_DOUBLE_EQ(number_quantile({1.0, 2.0, 4.0}, 0.5), 2.0);
  EXPECT_THROW(mass_quantile({}, 0.5), std::invalid_argument);
  EXPECT_THROW(mass_quantile({1.0}, 1.5), std::invalid_argument);
  EXPECT_THROW(number_quantile({1.0, -1.0}, 0.5), std::invalid_argument);
}

// ---- bad input: every case names the problem and the entry ----

TEST(Psd, valid_specs_pass_validation) {
  EXPECT_EQ(error_of(PsdSpec{}), "");
  EXPECT_EQ(error_of(table()), "");
  PsdSpec s = table();
  s.table_Q3.back() = 1.0 - 1e-12;  // rounding in a table read from a file is accepted
  EXPECT_EQ(error_of(s), "");
}

TEST(Psd, bad_table_cases_each_get_their_message) {
  struct Case {
    const char* what;
    void (*edit)(PsdSpec&);
    const char* expect;
  };
  const Case cases[] = {
      {"sizes differ", [](PsdSpec& s) { s.table_Q3.pop_back(); },
       "psd.table: table_d_m and table_Q3 sizes differ (6 vs 5)"},
      {"too few points",
       [](PsdSpec& s) {
         s.table_d_m = {20e-6};
         s.table_Q3 = {0.0};
       },
       "psd.table: needs at least 2 points, got 1"},
      {"d not increasing", [](PsdSpec& s) { s.table_d_m[3] = 36e-6; },
       "psd.table: d is not strictly increasing: d[3] = 3.6e-05 <= d[2] = 3.6e-05"},
      {"d decreasing", [](PsdSpec& s) { s.table_d_m[2] = 27e-6; },
       "psd.table: d is not strictly increasing: d[2] = 2.7e-05 <= d[1] = 2.8e-05"},
      {"d not positive", [](PsdSpec& s) { s.table_d_m[0] = 0.0; },
       "psd.table: d must be positive: d[0] = 0"},
      {"d not finite", [](PsdSpec& s) { s.table_d_m[4] = std::numeric_limits<double>::quiet_NaN(); },
       "psd.table: d[4] is not finite"},
      {"Q3 not finite", [](PsdSpec& s) { s.table_Q3[2] = std::numeric_limits<double>::infinity(); },
       "psd.table: Q3[2] is not finite"},
      {"first Q3 not 0", [](PsdSpec& s) { s.table_Q3[0] = 0.05; },
       "psd.table: first Q3 must be 0: Q3[0] = 0.05"},
      {"Q3 not monotone", [](PsdSpec& s) { s.table_Q3 = {0.0, 0.2, 0.5, 0.4, 0.9, 1.0}; },
       "psd.table: Q3 is not monotone: Q3[3] = 0.4 < Q3[2] = 0.5"},
      {"last Q3 not 1", [](PsdSpec& s) { s.table_Q3.back() = 0.95; },
       "psd.table: last Q3 must be 1: Q3[5] = 0.95"},
      {"last Q3 in percent", [](PsdSpec& s) { s.table_Q3 = {0, 10, 35, 70, 92, 100}; },
       "psd.table: last Q3 must be 1: Q3[5] = 100"},
      {"window outside the table",
       [](PsdSpec& s) {
         s.d_min_m = 70e-6;
         s.d_max_m = 80e-6;
       },
       "psd: truncation removes everything: no mass of the table"},
      {"window on a flat stretch",
       [](PsdSpec& s) {
         s.table_Q3 = {0.0, 0.3, 0.3, 0.8, 0.8, 1.0};
         s.d_min_m = 29e-6;
         s.d_max_m = 35e-6;
       },
       "psd: truncation removes everything: no mass of the table"},
      {"d_max <= d_min",
       [](PsdSpec& s) {
         s.d_min_m = 40e-6;
         s.d_max_m = 30e-6;
       },
       "psd: d_max_m = 3e-05 must be greater than d_min_m = 4e-05"},
      {"negative d_min", [](PsdSpec& s) { s.d_min_m = -1e-6; },
       "psd: d_min_m must be >= 0 (0 = no bound), got -1e-06"},
      {"unknown kind", [](PsdSpec& s) { s.kind = "gaussian"; },
       "psd.kind: unknown kind 'gaussian' (expected 'lognormal' or 'table')"},
  };
  for (const Case& c : cases) {
    PsdSpec s = table();
    c.edit(s);
    const std::string msg = error_of(s);
    EXPECT_NE(msg.find(c.expect), std::string::npos)
        << c.what << ": expected \"" << c.expect << "\" in \"" << msg << "\"";
    // draw_diameters validates too.
    std::mt19937_64 rng(1);
    EXPECT_THROW(draw_diameters(s, 10, rng), std::invalid_argument) << c.what;
  }
}

TEST(Psd, bad_lognormal_cases_each_get_their_message) {
  struct Case {
    PsdSpec spec;
    const char* expect;
  };
  PsdSpec disjoint = lognormal(31e-6, 0.1);
  disjoint.d_min_m = 50e-6;  // above d50 exp(2.5 * 0.1) = 39.8 µm
  PsdSpec tail = lognormal(31e-6, 0.01, 0.0);
  tail.d_min_m = 62e-6;  // 69 sigma above the median: no mass representable
  tail.d_max_m = 63e-6;
  const Case cases[] = {
      {lognormal(0.0, 0.1), "psd.lognormal: d50_3_m must be > 0, got 0"},
      {lognormal(-3e-5, 0.1), "psd.lognormal: d50_3_m must be > 0, got -3e-05"},
      {lognormal(31e-6, 0.0), "psd.lognormal: sigma_ln must be > 0, got 0"},
      {lognormal(31e-6, -0.1), "psd.lognormal: sigma_ln must be > 0, got -0.1"},
      {lognormal(31e-6, 0.1, -1.0), "psd.lognormal: truncate_sigma must be >= 0"},
      {disjoint, "psd: truncation removes everything: the diameter window"},
      {tail, "psd: truncation removes everything"},
  };
  for (const Case& c : cases) {
    const std::string msg = error_of(c.spec);
    EXPECT_NE(msg.find(c.expect), std::string::npos)
        << "expected \"" << c.expect << "\" in \"" << msg << "\"";
  }
}

}  // namespace
}  // namespace flexdem::specimen
