// Simple-cubic bonded lattice (spec §6): equal spheres at spacing l, each bonded to its six
// neighbours, with no Hertz contact engaged (a 1 µm surface gap), loaded in uniaxial tension
// along z through its end layers. Its static modulus equals kn A / l within 1% (Poisson ratio 0:
// the lateral bonds stay unloaded, and each column is a chain of nz - 1 springs kn A).
//
// Quasi-static loading: the top layer is pulled at constant speed over about three periods of the
// lowest axial mode, then held still while mass-proportional viscous damping removes the motion;
// the force is read at the end of each hold. Two load levels give both the secant and the
// incremental modulus. No mass scaling: the real masses and inertias are used.
#include <gtest/gtest.h>
#include "core/parallel.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "analysis/energy.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

constexpr int kNx = 6, kNy = 6, kNz = 30;
constexpr double kR = 15e-6, kGap = 1e-6, kL = 2 * kR + kGap;  // spacing l = 31 µm
constexpr double kKn = 1e15, kKt = kKn / 1.16, kRb = 11e-6, kRho = 3980.0;

std::string fmt_e(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", v);
  return buf;
}

struct Lattice {
  Model m;
  State s;
  std::vector<std::size_t> bottom, top;
  double dt = 0, omega1 = 0;
  Lattice() : m(testing::alumina_model(1.0)) {
    auto idx = [](int i, int j, int k) {
      return static_cast<std::uint32_t>((k * kNy + j) * kNx + i);
    };
    for (int k = 0; k < kNz; ++k)
      for (int j = 0; j < kNy; ++j)
        for (int i = 0; i < kNx; ++i) {
          const std::size_t a =
              s.particles.add(idx(i, j, k), {i * kL, j * kL, k * kL}, kR, kR, kRho);
          if (k == 0) bottom.push_back(a);
          if (k == kNz - 1) top.push_back(a);
        }
    for (int k = 0; k < kNz; ++k)
      for (int j = 0; j < kNy; ++j)
        for (int i = 0; i < kNx; ++i) {
          if (i + 1 < kNx) testing::bond(m, s, idx(i, j, k), idx(i + 1, j, k), kKn, kKt, kRb);
          if (j + 1 < kNy) testing::bond(m, s, idx(i, j, k), idx(i, j + 1, k), kKn, kKt, kRb);
          if (k + 1 < kNz) testing::bond(m, s, idx(i, j, k), idx(i, j, k + 1), kKn, kKt, kRb);
        }
    for (std::size_t a : bottom) s.particles.motion[a] = Motion::prescribed;
    for (std::size_t a : top) s.particles.motion[a] = Motion::prescribed;
    // Time step from an independent bound: a particle with six bonds, both ends moving, gives
    // omega^2 <= 2 * 6 * (stiffness) / (mass or inertia) for translation and rotation; use half of
    // the resulting 2/omega.
    const double A = std::numbers::pi * kRb * kRb, Ib = A * kRb * kRb / 4, J = 2 * Ib;
    const double mass = s.particles.mass(0), I = s.particles.inertia(0), arm = kL / 2;
    const double rot =
        kKt * A * arm * arm + kKn * Ib + kKt * J + kKt * A * arm * std::sqrt(I / mass);
    const double w2 = std::max(12 * kKn * A / mass, 12 * rot / I);
    dt = 0.5 * 2 / std::sqrt(w2);
    m.dt_s = dt;
    // Lowest axial mode of a fixed–fixed chain of nz - 1 springs kn A.
    omega1 = 2 * std::sqrt(kKn * A / mass) * std::sin(std::numbers::pi / (2 * (kNz - 1)));
    m.viscous_damping_per_s = omega1;  // damping ratio 0.5 on the lowest mode
  }
  double top_z() const { return s.particles.z[top[0]]; }
  /// Sum of the forces the lattice exerts on a layer [N].
  Vec3 layer_force(const std::vector<std::size_t>& layer) const {
    Vec3 f;
    for (std::size_t a : layer) f += s.particles.force(a);
    return f;
  }
  void set_top_speed(double v) {
    for (std::size_t a : top) s.particles.set_vel(a, {0, 0, v});
  }
};

TEST(SimpleCubicLattice, uniaxial_tension_modulus_equals_kn_A_over_spacing) {
  // One thread: about 1000 particles, where on a shared 2-core machine OpenMP barriers cost more
  // than they save; results do not depend on the thread count (test_determinism.cpp).
  struct OneThread {
    int saved = parallel::threads();
    OneThread() { parallel::set_threads(1); }
    ~OneThread() { parallel::set_threads(saved); }
  } one_thread;
  Lattice L;
  Engine e(L.m, L.s);
  const double A = std::numbers::pi * kRb * kRb;
  const double E_expect = kKn * A / kL;
  const double z0 = L.top_z(), length = (kNz - 1) * kL, area = kNx * kNy * kL * kL;
  const double T1 = 2 * std::numbers::pi / L.omega1;
  const auto ramp_steps = static_cast<std::int64_t>(3 * T1 / L.dt);
  // Hold until the slowest decay e^(-gamma t / 2) is below 1e-5.
  const auto hold_steps = static_cast<std::int64_t>(2 * std::log(1e5) / L.omega1 / L.dt);
  const double strain_step = 1e-4;  // small: geometric nonlinearity ~ strain

  std::vector<double> strain{0.0}, stress{0.0};
  for (int level = 1; level <= 2; ++level) {
    L.set_top_speed(strain_step * length / (static_cast<double>(ramp_steps) * L.dt));
    e.run(ramp_steps);
    L.set_top_speed(0.0);
    e.run(hold_steps);
    const double d = L.top_z() - z0;
    const Vec3 Ftop = L.layer_force(L.top), Fbot = L.layer_force(L.bottom);
    strain.push_back(d / length);
    stress.push_back(-Ftop.z / area);  // the lattice pulls the top layer back (-z)
    // Static equilibrium: the two end layers carry equal and opposite loads, no lateral load.
    EXPECT_NEAR(Fbot.z, -Ftop.z, 1e-4 * std::fabs(Ftop.z));
    EXPECT_LT(std::hypot(Ftop.x, Ftop.y), 1e-6 * std::fabs(Ftop.z));
    // Settled: kinetic energy is negligible next to the elastic energy.
    update_energy(L.m, L.s);
    EXPECT_LT(L.s.energy.kinetic_translational + L.s.energy.kinetic_rotational,
              1e-6 * L.s.energy.bond_elastic);
    EXPECT_EQ(L.s.energy.contact_elastic, 0.0);  // no Hertz contact engaged
    EXPECT_EQ(L.s.contacts.size(), 0u);
    EXPECT_NEAR(strain.back(), level * strain_step, 1e-6 * strain_step);
  }
  const double E_secant = stress[1] / strain[1];
  const double E_incr = (stress[2] - stress[1]) / (strain[2] - strain[1]);
  EXPECT_NEAR(E_secant, E_expect, 0.01 * E_expect);
  EXPECT_NEAR(E_incr, E_expect, 0.01 * E_expect);
  RecordProperty("E_secant_rel_error", fmt_e(E_secant / E_expect - 1.0));
  RecordProperty("E_incremental_rel_error", fmt_e(E_incr / E_expect - 1.0));
}

}  // namespace
}  // namespace flexdem
