// Uniaxial compression of a bonded simple-cubic lattice beam along x (tests_virtual/compression.hpp):
// the slope of stress over extensometer strain is the lattice modulus E = kn A / l (spec §6),
// the same modulus the beam shows in 3-point bending once the Timoshenko shear term with
// G = kt A / (2 l) is taken out; tension gives it too, and the run is bit-identical on 1 and 2
// threads.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "analysis/energy.hpp"
#include "analysis/line_fit.hpp"
#include "core/parallel.hpp"
#include "integrate/time_step.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"
#include "tests_virtual/bending.hpp"
#include "tests_virtual/compression.hpp"

namespace flexdem {
namespace {

constexpr double kL = 32e-6, kR = 15e-6, kKn = 1e15, kRatio = 1.16, kRb = 11e-6;
// The exact-beam geometry (test_bending_exact_beam.cpp: 135 x 8 x 8, span 112 l, L/h = 14), where
// 3-point bending is checked against the Timoshenko lattice beam to 3 %, and a short beam for
// the quicker checks.
struct Beam {
  int nx, nw;
};
constexpr Beam kExact{135, 8}, kShort{67, 6};
const double kA = std::numbers::pi * kRb * kRb;
const double kE = kKn * kA / kL;                    // lattice modulus [Pa]
const double kG = kKn / kRatio * kA / (2 * kL);     // lattice shear modulus [Pa]

struct Compressed {
  double E, r2, ke_max;
  std::uint64_t hash;
  std::vector<double> stress;
};

Compressed compress(Beam b, bool tension) {
  Model m = testing::alumina_model(0.0, 0.9, 0.0, 2e-6);
  State s;
  testing::bonded_lattice(m, s, {b.nx, b.nw, b.nw}, kL, kR, kKn, kKn / kRatio, kRb, 3e-6);
  compression::Spec spec;
  spec.strain_max = 2e-4;
  spec.v_load_m_s = 10e-3;
  spec.tension = tension;
  const compression::Layout lay = compression::setup(spec, s, b.nw * kL, b.nw * kL);
  // Damping (as in the bending test) takes the ringing of the start out; at constant speed its
  // force shifts the stress by ~ gamma rho v L, far below the stresses measured.
  m.viscous_damping_per_s = 1.5e5;
  Engine e(m, s);
  m.dt_s = estimate_time_step(m, s, 0.5, 0.01).dt_s;
  compression::Progress pr;
  std::vector<double> eps, sig;
  double ke_max = 0;
  Compressed out{};
  compression::run(spec, lay, m, s, e, 20, [&](const compression::Record& r) {
    out.stress.push_back(r.stress_Pa);
    if (r.strain_nominal < 0.3 * spec.strain_max) return;  // fit window 30-100 %
    eps.push_back(r.strain_gauge), sig.push_back(r.stress_Pa);
    ke_max = std::max(ke_max, r.kinetic_J / r.elastic_J);
  }, pr);
  EXPECT_TRUE(pr.done);
  const LineFit fit = fit_line(eps, sig);
  out.E = fit.slope, out.r2 = fit.r2, out.ke_max = ke_max, out.hash = state_hash(s);
  return out;
}

// The 3-point bending modulus of the same beam, with the Timoshenko shear compliance taken out:
// E = (L^3 / 48 I) / (1/k - L / (4 kappa G A)), k the fitted slope.
double bending_modulus(Beam b) {
  Model m = testing::alumina_model(0.0, 0.9, 0.0, 2e-6);
  State s;
  testing::bonded_lattice(m, s, {b.nx, b.nw, b.nw}, kL, kR, kKn, kKn / kRatio, kRb, 3e-6);
  bending::Spec spec;
  spec.span_m = 112 * kL;
  spec.a_m = 0.5 * spec.span_m;
  spec.v_load_m_s = spec.v_approach_m_s = 10e-3;
  spec.dz_max_m = 1e-6;
  bending::add_supports(spec, m, s);
  m.finalize_pairs(0.9, 0.0);
  m.viscous_damping_per_s = 1.5e5;
  Engine e(m, s);
  m.dt_s = estimate_time_step(m, s, 0.5, 0.01).dt_s;
  std::vector<double> dz, f;
  bending::run(spec, m, s, e, 50, [&](const bending::Record& r) {
    if (r.dz_m < 0.3 * spec.dz_max_m) return;
    dz.push_back(r.dz_m), f.push_back(r.f_upper_N);
  });
  const LineFit fit = fit_line(dz, f);
  const double w = b.nw * kL, h = b.nw * kL, L = spec.span_m;
  const double I = w * h * h * h / 12, kappa = 5.0 / 6.0;
  return L * L * L / (48 * I) / (1.0 / fit.slope - L / (4 * kappa * kG * w * h));
}

TEST(CompressionLatticeBeam, stress_over_gauge_strain_is_kn_A_over_l_and_the_bending_modulus) {
  const Compressed c = compress(kExact, false);
  const double E_bend = bending_modulus(kExact);
  std::printf("compression E = %.5g GPa (E/E_lattice = %.4f, r2 = %.6f, kinetic/elastic max "
              "%.3g); 3-point bending E (shear removed) = %.5g GPa (E/E_lattice = %.4f)\n",
              c.E * 1e-9, c.E / kE, c.r2, c.ke_max, E_bend * 1e-9, E_bend / kE);
  EXPECT_GT(c.r2, 0.999);
  EXPECT_LT(c.ke_max, 0.01);  // quasi-static
  EXPECT_NEAR(c.E / kE, 1.0, 0.01);
  EXPECT_NEAR(c.E / E_bend, 1.0, 0.03);
  // Compression positive: the stress rises with the shortening.
  EXPECT_GT(c.stress.back(), 0.5 * kE * 2e-4);
}

TEST(CompressionLatticeBeam, tension_gives_the_same_modulus_and_threads_give_the_same_bits) {
  Compressed one, two;
  {
    parallel::ScopedThreads t(1);
    one = compress(kShort, true);
  }
  {
    parallel::ScopedThreads t(2);
    two = compress(kShort, true);
  }
  EXPECT_EQ(one.hash, two.hash);
  EXPECT_NEAR(one.E / kE, 1.0, 0.01);
  EXPECT_GT(one.stress.back(), 0.5 * kE * 2e-4);  // tension positive in a tension test
}

}  // namespace
}  // namespace flexdem
