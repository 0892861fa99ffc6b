// Uniaxial compression and tension of the bonded simple-cubic lattice beam solved as static
// equilibria (tests_virtual/compression_static.hpp): the grips' particles are held where their
// grip has travelled, and the slope of stress over extensometer strain is the lattice modulus
// E = kn A / l (spec §6) that the explicit test gives (test_compression.cpp), on either linear
// method, with the same bits on 1 and 2 threads.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "analysis/energy.hpp"
#include "analysis/line_fit.hpp"
#include "core/parallel.hpp"
#include "support/scenes.hpp"
#include "tests_virtual/compression_static.hpp"

namespace flexdem {
namespace {

constexpr double kL = 32e-6, kR = 15e-6, kKn = 1e15, kRatio = 1.16, kRb = 11e-6;
const double kE = kKn * std::numbers::pi * kRb * kRb / kL;  // lattice modulus [Pa]

struct Outcome {
  double E = 0, r2 = 0;
  std::uint64_t hash = 0;
  quasi_static::StaticStats stats;
  std::vector<compression::Record> records;
};

Outcome compress_static(const std::string& method, bool tension) {
  Model m = testing::alumina_model(0.0, 0.9, 0.0, 2e-6);
  State s;
  testing::bonded_lattice(m, s, {67, 6, 6}, kL, kR, kKn, kKn / kRatio, kRb, 3e-6);
  compression::Spec spec;
  spec.strain_max = 2e-4;
  spec.tension = tension;
  const compression::Layout lay = compression::setup(spec, s, 6 * kL, 6 * kL);
  compression::StaticSpec ss;
  ss.solve.linear_solver = method;
  Outcome o;
  std::vector<double> eps, sig;
  o.stats = compression::run_static(spec, lay, ss, m, s, [&](const compression::Record& r) {
    o.records.push_back(r);
    if (r.strain_nominal < 0.3 * spec.strain_max) return;  // fit window 30-100 %
    eps.push_back(r.strain_gauge), sig.push_back(r.stress_Pa);
  });
  const LineFit fit = fit_line(eps, sig);
  o.E = fit.slope, o.r2 = fit.r2, o.hash = state_hash(s);
  return o;
}

TEST(CompressionStaticLattice, modulus_matches_kn_A_over_l_on_both_linear_methods) {
  for (const char* method : {"cholesky", "cg-gamg"}) {
    const Outcome o = compress_static(method, false);
    std::printf("static compression (%s): E/E_lattice = %.7f, r2 = %.9f, %d increments, %d Newton "
                "iterations\n", method, o.E / kE, o.r2, o.stats.increments, o.stats.newton_iterations);
    EXPECT_NEAR(o.E / kE, 1.0, 1e-4) << method;
    EXPECT_GT(o.r2, 0.999999) << method;
    EXPECT_LE(o.stats.residual_rel, 1e-8) << method;
    // The grips' reactions balance (no rigid motion is left to the supports: there are none).
    const compression::Record& last = o.records.back();
    EXPECT_NEAR(last.f_left_N, -last.f_right_N, 1e-6 * std::fabs(last.f_right_N)) << method;
    EXPECT_GT(last.stress_Pa, 0.0) << method << ": compression is positive";
  }
}

TEST(CompressionStaticLattice, tension_gives_the_modulus_of_compression) {
  const Outcome c = compress_static("cholesky", false), t = compress_static("cholesky", true);
  EXPECT_NEAR(t.E / c.E, 1.0, 1e-6);
  EXPECT_GT(t.records.back().stress_Pa, 0.0) << "tension is positive in a tension test";
}

// The grips' particles are prescribed: the nominal strain is the grips' travel exactly, and the
// extensometer between the gauge slabs of a uniform lattice reads it.
TEST(CompressionStaticLattice, prescribed_grips_travel_exactly_and_the_gauge_reads_the_strain) {
  const Outcome o = compress_static("cholesky", false);
  const compression::Record& last = o.records.back();
  EXPECT_DOUBLE_EQ(last.strain_nominal, 2e-4);
  EXPECT_NEAR(last.strain_gauge / last.strain_nominal, 1.0, 1e-3);
}

TEST(CompressionStaticLattice, has_the_same_bits_on_one_and_two_threads) {
  std::uint64_t h[2];
  for (int t = 1; t <= 2; ++t) {
    parallel::ScopedThreads team(t);
    h[t - 1] = compress_static("cg-gamg", false).hash;
  }
  EXPECT_EQ(h[0], h[1]);
}

}  // namespace
}  // namespace flexdem
