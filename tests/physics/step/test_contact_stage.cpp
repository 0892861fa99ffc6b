// The contact stage is generic over the contact law (step/contact_stage.hpp, laws/contact_pair.hpp):
// a second law, a linear normal spring written here in a dozen lines, runs through the same loop
// as Hertz–Mindlin and gives its force k (r_i + r_j - d) on overlapping pairs; Hertz–Mindlin
// through the stage gives the law's own eval bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "laws/contact_pair.hpp"
#include "laws/hertz_mindlin.hpp"
#include "neighbor/verlet_list.hpp"
#include "step/contact_stage.hpp"
#include "step/gather.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

/// A linear normal contact: F_j = k ov n while the spheres overlap by ov, no friction, no
/// damping, no history. Only its stiffness comes from the model: k = E* x 1 um.
struct LinearNormalContact {
  struct Params {
    double k;  // [N/m]
  };
  struct History {};
  template <class PP>
  static Params params(const PP& pp) {
    return {pp.E_star_Pa * 1e-6};
  }
  template <class C>
  static History history_at(const C&, std::size_t) {
    return {};
  }
  template <class C>
  static void store_history(C&, std::size_t, const History&) {}
  static void eval(const laws::ContactGeometry& g, const Params& p, History&, double,
                   laws::ContactLoad& out) {
    out = {};
    const double dist = std::sqrt(g.dx * g.dx + g.dy * g.dy + g.dz * g.dz);
    const double ov = g.ri + g.rj - dist;
    if (ov <= 0) return;
    const double f = p.k * ov / dist;  // along +n on j
    out.fx = f * g.dx, out.fy = f * g.dy, out.fz = f * g.dz;
  }
};

/// Three spheres in a row, each pair overlapping by a different amount, with the Verlet list
/// built.
State row_of_three(const Model& m) {
  State s;
  s.particles.add(1, {0, 0, 0}, 10e-6, 10e-6, 3980);
  s.particles.add(2, {19.9e-6, 0.3e-6, 0}, 10e-6, 10e-6, 3980);
  s.particles.add(3, {39.7e-6, 0, 0.2e-6}, 10e-6, 10e-6, 3980);
  verlet_rebuild(s.particles, Partners{}, m.neighbor_skin_m, false, s.contacts);
  return s;
}

/// Hertz–Mindlin's full evaluation of the pair (i, j) over a step of 1e-9 s, with radii r, as
/// the stage's general loop forms its geometry.
laws::HertzMindlin::Load full_eval(const Model& m, const Particles& p, const avec<double>& r,
                                   std::uint32_t i, std::uint32_t j,
                                   laws::HertzMindlin::History& h) {
  const laws::HertzMindlin::Geometry g{
      p.x[j] - p.x[i],   p.y[j] - p.y[i],   p.z[j] - p.z[i],   r[i],    r[j],
      p.vx[j] - p.vx[i], p.vy[j] - p.vy[i], p.vz[j] - p.vz[i], p.wx[i], p.wy[i],
      p.wz[i],           p.wx[j],           p.wy[j],           p.wz[j],
      1.0 / (p.inv_mass[i] + p.inv_mass[j])};
  laws::HertzMindlin::Load out;
  laws::HertzMindlin::eval(g, laws::HertzMindlin::params(m.pp(0, 0)), h, 1e-9, out);
  return out;
}

TEST(ContactStage, a_second_law_runs_through_the_same_loop_with_its_own_force) {
  const Model m = testing::alumina_model(1e-9);
  State s = row_of_three(m);
  ASSERT_EQ(s.contacts.size(), 2u);  // 1-2 and 2-3 (1 and 3 are beyond the skin)
  Workspace w;
  w.contact_partners = build_partners(s.particles.size(), s.contacts.i, s.contacts.j,
                                      s.particles.id);
  contact_stage<LinearNormalContact>(m, s, w, 1e-9);
  gather_pair_loads(s.particles, w);
  const double k = m.pp(0, 0).E_star_Pa * 1e-6;
  const Particles& p = s.particles;
  // Particle 1 touches 2 only: it is pushed away from 2 by k ov along the line of centres.
  const Vec3 d12 = p.pos(1) - p.pos(0);
  const double ov12 = 20e-6 - norm(d12);
  const Vec3 f1 = d12 / norm(d12) * (-k * ov12);
  EXPECT_NEAR(p.fx[0], f1.x, 1e-12 * k * ov12);
  EXPECT_NEAR(p.fy[0], f1.y, 1e-12 * k * ov12);
  EXPECT_EQ(p.tx[0], 0.0);
  // Forces balance over the three (a central law).
  EXPECT_NEAR(p.fx[0] + p.fx[1] + p.fx[2], 0.0, 1e-15 * k * ov12);
}

TEST(ContactStage, hertz_mindlin_through_the_stage_is_its_eval_bit_for_bit) {
  // Damped and frictional: the full evaluation, loads in the per-pair slots.
  const Model m = testing::alumina_model(1e-9, 0.9, 0.3);
  State s = row_of_three(m);
  s.particles.vx[1] = 0.02, s.particles.wz[2] = 300;
  Workspace w;
  contact_forces(m, s, w, 1e-9);
  const Particles& p = s.particles;
  for (std::size_t k = 0; k < s.contacts.size(); ++k) {
    const std::uint32_t i = s.contacts.i[k], j = s.contacts.j[k];
    laws::HertzMindlin::History h{0, 0, 0};
    const laws::HertzMindlin::Load out = full_eval(m, p, p.radius, i, j, h);
    ASSERT_FALSE(w.contact_forces_only);
    const double* sl = w.contact_loads.slot(k);
    EXPECT_EQ(sl[3], out.fx) << k;
    EXPECT_EQ(sl[4], out.fy) << k;
    EXPECT_EQ(sl[8], out.mjz) << k;
    EXPECT_EQ(s.contacts.dtx[k], h.tx) << k;
  }
}

TEST(ContactStage, elastic_frictionless_contacts_give_the_full_evaluation_s_loads_to_the_bit) {
  // Every pair elastic and frictionless (the generator's compaction): the stage writes forces
  // only, and the gathered forces and torques must be those of the full evaluation's slots, bit
  // for bit, on a random cloud with moving, spinning particles and candidates out of contact.
  const Model m = testing::alumina_model(1e-9, 1.0, 0.0, 3e-6);
  State s;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 400; ++k) {
    const double r = 8e-6 * (1 + u(rng));
    s.particles.add(10 + 7 * k, {150e-6 * u(rng), 150e-6 * u(rng), 150e-6 * u(rng)}, r, r + 3e-6,
                    3980);
    s.particles.vx.back() = u(rng) - 0.5, s.particles.wz.back() = 1e3 * (u(rng) - 0.5);
  }
  for (bool shells : {false, true}) {
    s.use_contact_radius = shells;
    verlet_rebuild(s.particles, Partners{}, m.neighbor_skin_m, shells, s.contacts);
    Workspace lean;
    lean.contact_partners = build_partners(s.particles.size(), s.contacts.i, s.contacts.j,
                                           s.particles.id);
    Workspace full = lean;
    EXPECT_EQ(contact_forces(m, s, lean, 1e-9), 0.0);
    ASSERT_TRUE(lean.contact_forces_only);
    // The full evaluation of every pair into the slots, as the stage's general loop does.
    const Particles& p = s.particles;
    const avec<double>& r = shells ? p.contact_radius : p.radius;
    const std::size_t nc = s.contacts.size();
    full.contact_loads.resize(nc);
    std::size_t touching = 0;
    for (std::size_t k = 0; k < nc; ++k) {
      const std::uint32_t i = s.contacts.i[k], j = s.contacts.j[k];
      laws::HertzMindlin::History h{0, 0, 0};
      const laws::HertzMindlin::Load out = full_eval(m, p, r, i, j, h);
      double* sl = full.contact_loads.slot(k);
      sl[0] = out.mix, sl[1] = out.miy, sl[2] = out.miz, sl[3] = out.fx, sl[4] = out.fy;
      sl[5] = out.fz, sl[6] = out.mjx, sl[7] = out.mjy, sl[8] = out.mjz;
      EXPECT_EQ(std::memcmp(sl + 3, &lean.contact_forces[3 * k], 3 * sizeof(double)), 0) << k;
      if (out.fx != 0) ++touching;
    }
    full.contact_forces_only = false;
    EXPECT_GT(touching, 100u);
    EXPECT_LT(touching, nc);  // some candidates out of contact
    State a = s, b = s;
    gather_pair_loads(a.particles, lean);
    gather_pair_loads(b.particles, full);
    for (const auto q : {&Particles::fx, &Particles::fy, &Particles::fz, &Particles::tx,
                         &Particles::ty, &Particles::tz})
      EXPECT_EQ(std::memcmp((a.particles.*q).data(), (b.particles.*q).data(),
                            p.size() * sizeof(double)),
                0)
          << "shells " << shells;
  }
}


TEST(ContactStage, a_frictionless_pass_zeroes_a_frictional_history_once_and_keeps_it_zero) {
  // The frictionless pass skips rewriting a history known to be zero (Contacts::history_zero).
  // A frictional pass before it leaves a history and clears the flag: the frictionless pass must
  // then write the zeros, and after it the flag stands and the forces keep their bits.
  const Model fric = testing::alumina_model(1e-9, 0.9, 0.3);
  const Model lean = testing::alumina_model(1e-9, 1.0, 0.0);
  State s = row_of_three(fric);
  EXPECT_TRUE(s.contacts.history_zero);  // a fresh list carries nothing
  s.particles.vx[1] = 0.02, s.particles.wz[2] = 300;
  Workspace w;
  w.contact_partners = build_partners(s.particles.size(), s.contacts.i, s.contacts.j,
                                      s.particles.id);
  contact_forces(fric, s, w, 1e-9);
  ASSERT_FALSE(w.contact_forces_only);
  EXPECT_FALSE(s.contacts.history_zero);
  std::size_t with_history = 0;
  for (std::size_t k = 0; k < s.contacts.size(); ++k)
    with_history += s.contacts.dtx[k] != 0 || s.contacts.dty[k] != 0 || s.contacts.dtz[k] != 0;
  ASSERT_GT(with_history, 0u);  // the test needs a history to clear
  contact_forces(lean, s, w, 1e-9);
  ASSERT_TRUE(w.contact_forces_only);
  EXPECT_TRUE(s.contacts.history_zero);
  const avec<double> first = w.contact_forces;
  for (std::size_t k = 0; k < s.contacts.size(); ++k) {
    EXPECT_EQ(std::signbit(s.contacts.dtx[k]) || s.contacts.dtx[k] != 0, false) << k;
    EXPECT_EQ(std::signbit(s.contacts.dty[k]) || s.contacts.dty[k] != 0, false) << k;
    EXPECT_EQ(std::signbit(s.contacts.dtz[k]) || s.contacts.dtz[k] != 0, false) << k;
  }
  contact_forces(lean, s, w, 1e-9);
  EXPECT_EQ(std::memcmp(first.data(), w.contact_forces.data(), first.size() * sizeof(double)), 0);
  // A rebuild that carries history clears the flag; one that carries none sets it.
  contact_forces(fric, s, w, 1e-9);
  verlet_rebuild(s.particles, Partners{}, fric.neighbor_skin_m, false, s.contacts);
  EXPECT_FALSE(s.contacts.history_zero);
}

}  // namespace
}  // namespace flexdem
