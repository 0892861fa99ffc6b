// Engine behaviour that is not a force law: the contact-radius switch and the numerical guards.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "core/errors.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

TEST(Engine, switch_from_contact_to_physical_radius_removes_shell_contacts) {
  // Physical spheres 2 um apart, 6 um shells: the contact radii overlap, the physical ones don't.
  const Model m = testing::alumina_model(1e-10, 1.0, 0.0, 1e-6);
  State s;
  s.particles.add(1, {0, 0, 0}, 15e-6, 21e-6, 3980);
  s.particles.add(2, {32e-6, 0, 0}, 15e-6, 21e-6, 3980);
  s.use_contact_radius = true;
  Engine e(m, s);
  EXPECT_LT(s.particles.fx[0], 0.0);  // pushed apart through the shells
  e.set_use_contact_radius(false);
  e.step();
  EXPECT_EQ(s.particles.fx[0], 0.0);
  EXPECT_EQ(s.particles.fx[1], 0.0);
}

TEST(Engine, refresh_after_bonding_a_contact_pair_moves_it_from_contacts_to_bonds) {
  // Two overlapping spheres push apart through their contact. Bonding them and refreshing must
  // drop the pair from the contact list (only the bond and its elastic Hertz act) and rebuild the
  // per-particle partner lists that the gather reads.
  const Model m = testing::alumina_model(1e-10, 1.0, 0.0, 1e-6);
  State s;
  s.particles.add(1, {0, 0, 0}, 15e-6, 15e-6, 3980);
  s.particles.add(2, {29.9e-6, 0, 0}, 15e-6, 15e-6, 3980);
  Engine e(m, s);
  ASSERT_EQ(s.contacts.size(), 1u);
  const double f_contact = s.particles.fx[1];
  ASSERT_GT(f_contact, 0.0);
  testing::bond(m, s, 0, 1, 1e15, 1e15 / 1.16, 11e-6);
  e.refresh();
  EXPECT_EQ(s.contacts.size(), 0u);
  EXPECT_EQ(e.workspace().contact_partners.entry.size(), 0u);
  // The bond carries no load yet, so the force is the bonded-pair Hertz alone, which equals the
  // elastic part of the frictionless, undamped (e = 1) contact force at rest.
  EXPECT_NEAR(s.particles.fx[1], f_contact, 1e-12 * f_contact);
}

TEST(Engine, nan_force_stops_the_run_naming_particle_step_and_quantity) {
  const Model m = testing::alumina_model(1e-10);
  State s;
  s.particles.add(7, {0, 0, 0}, 15e-6, 15e-6, 3980);
  s.particles.add(9, {40e-6, 0, 0}, 15e-6, 15e-6, 3980);
  Engine e(m, s);
  e.step();
  s.particles.vy[1] = std::numeric_limits<double>::quiet_NaN();
  try {
    e.step();
    FAIL() << "a NaN velocity must stop the run";
  } catch (const NumericalError& err) {
    const std::string msg = err.what();
    EXPECT_NE(msg.find("particle 9"), std::string::npos) << msg;
    EXPECT_NE(msg.find("step 2"), std::string::npos) << msg;
    EXPECT_NE(msg.find("velocity y"), std::string::npos) << msg;
  }
}

TEST(Engine, particle_moving_too_far_in_one_step_is_a_blow_up) {
  const Model m = testing::alumina_model(1e-6);
  State s;
  s.particles.add(3, {0, 0, 0}, 15e-6, 15e-6, 3980);
  s.particles.set_vel(0, {10.0, 0, 0});  // 10 um per step: 0.67 of the radius
  Engine e(m, s);
  try {
    e.step();
    FAIL() << "a runaway particle must stop the run";
  } catch (const NumericalError& err) {
    const std::string msg = err.what();
    EXPECT_NE(msg.find("particle 3"), std::string::npos) << msg;
    EXPECT_NE(msg.find("time step too large"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace flexdem
