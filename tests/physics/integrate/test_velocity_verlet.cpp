// The drift of velocity Verlet's first half-step (integrate/velocity_verlet.cpp) measures, as it
// moves the particles, the largest squared displacement from the Verlet list's reference
// positions; the neighbour check takes that measure instead of reading the particles again
// (neighbor/verlet_list.hpp). It must be the check's own measure to the bit, so the list is
// rebuilt at exactly the same steps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <random>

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

}  // namespace
}  // namespace flexdem
