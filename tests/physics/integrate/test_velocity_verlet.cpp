// The drift of velocity Verlet's first half-step (integrate/velocity_verlet.cpp) measures, as it
// moves the particles, the largest squared displacement from the Verlet list's reference
// positions; the neighbour check takes that measure instead of reading the particles again
// (neighbor/verlet_list.hpp). It must be the check's own measure to the bit, so the list is
// rebuilt at exactly the same steps.
// A block of particles that neither spin nor feel a torque steps only its translations, with the
// bits of the full update; and the second half-kick's FIRE sums (integrate/power_sums.hpp) are
// those of a pass of their own.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <vector>

#include "core/blocks.hpp"
#include "integrate/power_sums.hpp"
#include "integrate/velocity_verlet.hpp"
#include "neighbor/verlet_list.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

TEST(VelocityVerlet, drift_measures_the_displacement_from_the_verlet_reference_to_the_bit) {
  const Model m = testing::alumina_model(2e-8);
  State s;
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 3000; ++k) {  // several work blocks
    s.particles.add(k, {300e-6 * u(rng), 300e-6 * u(rng), 300e-6 * u(rng)}, 10e-6, 10e-6, 3980);
    s.particles.vx.back() = u(rng), s.particles.vy.back() = u(rng);
    s.particles.fz.back() = 1e-3 * u(rng);
  }
  // No list yet: nothing to measure against.
  EXPECT_EQ(integrate_first_half(m, s).ref_d2_max, -1.0);
  verlet_rebuild(s.particles, Partners{}, m.neighbor_skin_m, false, s.contacts);
  int rebuilds = 0;
  for (int step = 0; step < 60; ++step) {
    const DriftReport d = integrate_first_half(m, s);
    const Particles& p = s.particles;
    double worst = 0;
    for (std::size_t a = 0; a < p.size(); ++a) {
      const double dx = p.x[a] - s.contacts.ref_x[a], dy = p.y[a] - s.contacts.ref_y[a],
                   dz = p.z[a] - s.contacts.ref_z[a];
      worst = std::max(worst, dx * dx + dy * dy + dz * dz);
    }
    ASSERT_EQ(std::memcmp(&worst, &d.ref_d2_max, sizeof worst), 0) << "step " << step;
    const bool own = verlet_needs_rebuild(p, s.contacts, m.neighbor_skin_m, false);
    ASSERT_EQ(verlet_needs_rebuild(p, s.contacts, m.neighbor_skin_m, false, d.ref_d2_max), own);
    if (own) {
      ++rebuilds;
      verlet_rebuild(p, Partners{}, m.neighbor_skin_m, false, s.contacts);
    }
  }
  EXPECT_GT(rebuilds, 2);  // the particles moved far enough, now and then
}

/// 3,000 particles (12 work blocks, 3 reduce blocks) with random velocities and forces, a few
/// prescribed; no spin, no torque, identity orientations.
State still_cloud() {
  State s;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 3000; ++k) {
    s.particles.add(k, {300e-6 * u(rng), 300e-6 * u(rng), 300e-6 * u(rng)},
                    10e-6 * (1 + 0.2 * u(rng)), 10e-6, 3980);
    s.particles.vx.back() = u(rng), s.particles.vy.back() = u(rng), s.particles.vz.back() = u(rng);
    s.particles.fx.back() = 1e-3 * u(rng), s.particles.fz.back() = 1e-3 * u(rng);
    if (k % 97 == 0) s.particles.motion.back() = Motion::prescribed;
  }
  return s;
}

TEST(VelocityVerlet, translations_have_the_same_bits_whether_or_not_their_block_spins) {
  const Model m = testing::alumina_model(2e-8);
  State a = still_cloud(), b = still_cloud();
  // In b one particle of every other work block spins and one feels a torque: those blocks take
  // the full update, the others the translations' loop; a takes the translations' loop in all.
  std::vector<std::size_t> marked;
  for (std::size_t k = 7; k < b.particles.size(); k += 2 * kWorkBlock) {
    b.particles.wy[k] = 300.0;
    b.particles.tz[k + 1] = 1e-9;
    marked.push_back(k), marked.push_back(k + 1);
  }
  for (int step = 0; step < 5; ++step) {
    integrate_first_half(m, a), integrate_first_half(m, b);
    ASSERT_TRUE(integrate_second_half(m, a));
    ASSERT_TRUE(integrate_second_half(m, b));
  }
  const Particles &pa = a.particles, &pb = b.particles;
  for (const auto q : {&Particles::x, &Particles::y, &Particles::z, &Particles::vx,
                       &Particles::vy, &Particles::vz})
    EXPECT_EQ(std::memcmp((pa.*q).data(), (pb.*q).data(), pa.size() * sizeof(double)), 0);
  for (std::size_t k = 0; k < pa.size(); ++k) {  // a: nothing turned
    ASSERT_EQ(pa.wx[k], 0.0);
    ASSERT_EQ(pa.wy[k], 0.0);
    ASSERT_EQ(pa.wz[k], 0.0);
    ASSERT_EQ(pa.qw[k], 1.0);
    ASSERT_EQ(pa.qy[k], 0.0);
  }
  // b's spinning particles turned, and the torqued one was spun up by its kicks.
  EXPECT_NE(pb.qy[marked[0]], 0.0);
  EXPECT_GT(pb.wz[marked[1]], 0.0);
}

TEST(VelocityVerlet, the_second_half_kick_makes_fire_s_sums_to_the_bits_of_their_own_pass) {
  const Model m = testing::alumina_model(2e-8);
  State a = still_cloud(), b = still_cloud();
  b.particles.wx[100] = 5.0;  // one block on the full update
  a.particles.wx[100] = 5.0;
  PowerSums made;
  ASSERT_TRUE(integrate_second_half(m, a, &made));
  ASSERT_TRUE(integrate_second_half(m, b));
  for (const auto q : {&Particles::vx, &Particles::vy, &Particles::vz, &Particles::wx})
    EXPECT_EQ(std::memcmp((a.particles.*q).data(), (b.particles.*q).data(),
                          a.particles.size() * sizeof(double)),
              0);
  const PowerSums own = power_sums(b.particles);
  EXPECT_EQ(std::memcmp(&made, &own, sizeof made), 0);
  EXPECT_NE(own.power, 0.0);
  // Prescribed particles are left out: with all of them free the sums change.
  for (auto& mo : b.particles.motion) mo = Motion::free;
  EXPECT_NE(power_sums(b.particles).v2, own.v2);
}

}  // namespace
}  // namespace flexdem
