// The quasi-static system (quasi_static/system.hpp): the stiffness blocks it assembles equal the
// derivative of the loads it evaluates, by central finite differences, for every entry of a
// bond's 12 x 12 block (rotations included), and the support contact's block is the Hertz
// normal stiffness with the documented geometric term left out; a sliding contact's shear spring
// is its consistent stiffness across the slip; a debris particle's contacts are frictionless.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "core/bodies.hpp"
#include "core/parallel.hpp"
#include "quasi_static/system.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

using quasi_static::Evaluation;
using quasi_static::System;

// Two unequal spheres along an oblique normal with a 3 um gap, bonded at rest (zero loads).
void two_bonded_spheres(Model& m, State& s) {
  m = testing::alumina_model(0.0);
  const double ri = 14e-6, rj = 9e-6, gap = 3e-6;
  const double v[3] = {0.3, -0.5, 0.81};
  const double L = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  const double d = ri + rj + gap;
  s.particles.add(0, Vec3{0, 0, 0}, ri, ri, 3950.0);
  s.particles.add(1, Vec3{d * v[0] / L, d * v[1] / L, d * v[2] / L}, rj, rj, 3950.0);
  testing::bond(m, s, 0, 1, 1e15, 1e15 / 1.16, 11e-6);
}

TEST(QuasiStaticSystem, bond_block_is_the_derivative_of_the_loads_for_every_entry) {
  Model m;
  State s;
  two_bonded_spheres(m, s);
  const System sys(m, s, quasi_static::SystemOptions{});
  std::vector<double> q(12, 0.0);
  Evaluation ev;
  sys.evaluate(q, true, ev);
  ASSERT_EQ(ev.pairs.size(), 1u);
  double K[12][12];
  ev.pairs[0].block(K);
  // Entries mix N/m, N/rad and N m/rad: each is compared with the largest entry of its own kind
  // (force or moment row, displacement or rotation column).
  double kmax[2][2] = {};
  for (int r = 0; r < 12; ++r)
    for (int c = 0; c < 12; ++c) {
      double& k = kmax[(r % 6) >= 3][(c % 6) >= 3];
      k = std::max(k, std::fabs(K[r][c]));
    }
  for (const auto& row : kmax)
    for (double k : row) ASSERT_GT(k, 0.0);
  // Column c of -K is d(load)/d(q_c); steps of 1e-12 m and 1e-7 rad (loads are linear in q to
  // first order, the second-order terms are the turn of the normal).
  for (int c = 0; c < 12; ++c) {
    const double h = (c % 6) < 3 ? 1e-12 : 1e-7;
    std::vector<double> qp(12, 0.0), qm(12, 0.0);
    qp[c] = h, qm[c] = -h;
    Evaluation ep, em;
    sys.evaluate(qp, false, ep);
    sys.evaluate(qm, false, em);
    for (int r = 0; r < 12; ++r) {
      const double fd = -(ep.load[r] - em.load[r]) / (2 * h);
      EXPECT_NEAR(fd, K[r][c], 1e-6 * kmax[(r % 6) >= 3][(c % 6) >= 3]) << "row " << r << " column " << c;
    }
  }
}

TEST(QuasiStaticSystem, support_block_is_the_hertz_normal_stiffness_without_the_geometric_term) {
  Model m = testing::alumina_model(0.0);
  State s;
  const double r = 10e-6, R = 100e-6, overlap = 50e-9;
  s.particles.add(0, Vec3{0, 0, 0}, r, r, 3950.0);
  BodyShape sh;
  sh.name = "upper";
  sh.radius_m = R;
  sh.length_m = 1e-3;
  m.bodies.push_back(sh);
  m.finalize_pairs(1.0, 0.0);
  BodyState bs;
  bs.position = Vec3{0, 0, r + R - overlap};  // cylinder above, pressing down
  s.bodies.push_back(bs);
  const System sys(m, s, quasi_static::SystemOptions{});
  std::vector<double> q(6, 0.0);
  Evaluation ev;
  sys.evaluate(q, true, ev);
  ASSERT_EQ(ev.selves.size(), 1u);
  const auto& K = ev.selves[0].K;
  const double F = -ev.load[2];  // the support pushes the particle down
  ASSERT_GT(F, 0.0);
  auto fd = [&](int c, int row) {
    const double h = 1e-12;
    std::vector<double> qp(6, 0.0), qm(6, 0.0);
    qp[c] = h, qm[c] = -h;
    Evaluation ep, em;
    sys.evaluate(qp, false, ep);
    sys.evaluate(qm, false, em);
    return -(ep.load[row] - em.load[row]) / (2 * h);
  };
  // Along the normal: the Hertz stiffness dF/d(overlap) = 3F / (2 overlap).
  EXPECT_NEAR(K[2][2], 1.5 * F / overlap, 1e-9 * K[2][2]);
  EXPECT_NEAR(fd(2, 2), K[2][2], 1e-6 * K[2][2]);
  // Across it, in x: the loads' derivative is the turn of the normal, -F / (R + r - overlap),
  // which the block leaves out (docs/static-solver.md).
  EXPECT_EQ(K[0][0], 0.0);
  EXPECT_NEAR(fd(0, 0), -F / (R + r - overlap), 1e-6 * F / R);
  // Along the cylinder's axis nothing changes.
  EXPECT_NEAR(fd(1, 1), 0.0, 1e-9 * K[2][2]);
}

// The evaluation runs over the thread team in blocks of rows (System::run): each row must sum
// its pairs' loads in the pairs' order whatever the blocks, and each tangent entry be written
// once, so that a run has the same bits on any number of threads, and the bits of the commit's
// one serial pass. A 100 x 15 x 20 lattice beam (30,000 spheres: 4, 8 and 12 row blocks on 1, 2
// and 3 threads) of overlapping spheres, every fifth bond broken so that its pair is a touching
// Hertz contact, at a trial point off the lattice.
TEST(QuasiStaticSystem, evaluation_has_the_same_bits_on_any_number_of_threads_and_as_the_commit) {
  Model m = testing::alumina_model(0.0);
  State s;
  testing::bonded_lattice(m, s, {100, 15, 20}, 32e-6, 16.2e-6, 1e15, 1e15 / 1.16, 11e-6, 3e-6);
  m.finalize_pairs(0.9, 0.0);
  auto& b = s.bonds.parallel();
  for (std::size_t k = 0; k < b.size(); k += 5) b.intact[k] = 0;
  const std::size_t n = s.particles.size();
  quasi_static::SystemOptions so;
  so.contact_margin_m = 1e-6;
  const System sys(m, s, so);
  ASSERT_GT(sys.candidate_contacts(), b.size() / 6);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> q(6 * n);
  for (std::size_t k = 0; k < q.size(); ++k) q[k] = (k % 6) < 3 ? 2e-8 * u(rng) : 1e-4 * u(rng);
  std::vector<Evaluation> ev(3);
  for (int t = 1; t <= 3; ++t) {
    const parallel::ScopedThreads team(t);
    sys.evaluate(q, true, ev[static_cast<std::size_t>(t - 1)]);
  }
  ASSERT_GT(ev[0].active_contacts, 0u);
  ASSERT_EQ(ev[0].pairs.size(), b.size() - (b.size() + 4) / 5 + sys.candidate_contacts());
  for (std::size_t t = 1; t < 3; ++t) {
    ASSERT_EQ(ev[t].load, ev[0].load) << (t + 1) << " threads against 1: loads";
    ASSERT_EQ(ev[t].active_contacts, ev[0].active_contacts);
    ASSERT_EQ(ev[t].pairs.size(), ev[0].pairs.size());
    for (std::size_t k = 0; k < ev[0].pairs.size(); ++k) {
      const auto &a = ev[t].pairs[k], &r = ev[0].pairs[k];
      ASSERT_TRUE(a.i == r.i && a.j == r.j &&
                  std::memcmp(&a.point, &r.point, sizeof(a.point)) == 0)
          << (t + 1) << " threads against 1: pair " << k;
    }
  }
  // The pairs in order: the intact bonds, then the candidates.
  std::size_t k = 0;
  for (std::size_t e = 0; e < b.size(); ++e)
    if (b.intact[e]) {
      ASSERT_EQ(ev[0].pairs[k].i, b.i[e]) << "pair " << k;
      ASSERT_EQ(ev[0].pairs[k].j, b.j[e]) << "pair " << k;
      ++k;
    }
  // The commit's loads (one pass over every pair, histories written back) are the same bits.
  sys.commit(q, s);
  for (std::size_t a = 0; a < n; ++a) {
    const double f[6] = {s.particles.fx[a], s.particles.fy[a], s.particles.fz[a],
                         s.particles.tx[a], s.particles.ty[a], s.particles.tz[a]};
    for (int c = 0; c < 6; ++c) ASSERT_EQ(f[c], ev[0].load[6 * a + c]) << "particle " << a;
  }
}

}  // namespace
}  // namespace flexdem

namespace flexdem {
namespace {

// Two unbonded spheres overlapping by 0.2 um along x, with friction 0.5: moved across the normal
// by u along y, the contact sticks while S_t u < mu F_n and slides beyond. Sliding, the
// tangential load stays on the Coulomb cone whatever further slip is added, and the tangent
// leaves the shear spring out, as that derivative says; sticking, it keeps it.
// Two touching spheres with friction 0.5, j displaced by u along y (and w along z); the
// evaluation at that trial increment, with the tangent.
struct TouchingPair {
  static constexpr double r = 10e-6, overlap = 0.2e-6;
  Model m = testing::alumina_model(0.0, 1.0, 0.5);
  State s;
  quasi_static::SystemOptions so;
  explicit TouchingPair(bool debris = false) {
    s.particles.add(0, Vec3{0, 0, 0}, r, r, 3950.0);
    s.particles.add(1, Vec3{2 * r - overlap, 0, 0}, r, r, 3950.0);
    so.contact_margin_m = 1e-6;
    if (debris) so.debris = {0, 1};
  }
  Evaluation at(double u, double w = 0.0, bool tangent = true) const {
    const System sys(m, s, so);
    std::vector<double> q(12, 0.0);
    q[6 + 1] = u, q[6 + 2] = w;
    Evaluation ev;
    sys.evaluate(q, tangent, ev);
    return ev;
  }
};

TEST(QuasiStaticSystem, a_sliding_contact_has_the_consistent_shear_stiffness_across_its_slip) {
  const TouchingPair pair;
  const Evaluation stick = pair.at(1e-10), slide = pair.at(2e-7);
  ASSERT_EQ(stick.pairs.size(), 1u);
  const double St = stick.pairs[0].point.k.shear, k = slide.pairs[0].point.k.shear;
  EXPECT_GT(St, 0.0);
  EXPECT_GT(slide.pairs[0].point.k.normal, 0.0);
  // Sliding along y, F_t = -mu F_n t/|t|: across the slip (along z) the load turns with the
  // trial displacement, -d F_z / d w = mu F_n / |t|, a fraction of the stick spring, less the
  // normal force's turn F_n / d (the geometric stiffness the tangent leaves out, system.hpp).
  // The tangent's shear spring is mu F_n / |t| (central differences; relative 1e-3, the
  // square of the normal's tilt u / d by the slip, 1e-4, that both leave out).
  const double h = 1e-10;
  const double dFz =
      (pair.at(2e-7, h, false).load[6 + 2] - pair.at(2e-7, -h, false).load[6 + 2]) / (2 * h);
  const Vec3 d{2 * TouchingPair::r - TouchingPair::overlap, 2e-7, 0};
  const Vec3 n = d * (1.0 / norm(d));
  const double Fn = slide.load[6] * n.x + slide.load[7] * n.y + slide.load[8] * n.z;
  EXPECT_LT(k, 0.5 * St);
  EXPECT_NEAR(-dFz + Fn / norm(d), k, 1e-3 * k);
  // Along the slip the load does not change (to the turn of the normal that the displacement
  // makes, second order), where the stick spring would give S_t per metre: the pair point's one
  // shear spring overstates it there by k, a fraction of S_t that falls as the slip grows.
  const double dFy =
      (pair.at(2e-7 + h, 0.0, false).load[6 + 1] - pair.at(2e-7 - h, 0.0, false).load[6 + 1]) / (2 * h);
  EXPECT_LT(std::fabs(dFy), 0.05 * St);
  EXPECT_LT(pair.at(4e-7).pairs[0].point.k.shear, 0.6 * k);
}

TEST(QuasiStaticSystem, a_debris_particle_s_contacts_are_frictionless) {
  // The same pair with both marked debris (SystemOptions::debris): the normal force as before,
  // no tangential force and no shear spring whether it would stick or slide.
  const TouchingPair frictional, debris(true);
  for (double u : {1e-8, 1e-6}) {
    const Evaluation a = frictional.at(u), b = debris.at(u);
    const Vec3 d{2 * TouchingPair::r - TouchingPair::overlap, u, 0};  // i -> j, trial increment
    const Vec3 n = d * (1.0 / norm(d));
    const Vec3 fa{a.load[6], a.load[7], a.load[8]}, fb{b.load[6], b.load[7], b.load[8]};
    EXPECT_GT(norm(cross(fa, n)), 0.03 * norm(fa));  // stick S_t u, or slide mu F_n
    EXPECT_LT(norm(cross(fb, n)), 1e-12 * norm(fb));
    EXPECT_NEAR(dot(fb, n), dot(fa, n), 1e-12 * norm(fa));
    EXPECT_EQ(b.pairs[0].point.k.shear, 0.0);
    EXPECT_EQ(b.pairs[0].point.k.normal, a.pairs[0].point.k.normal);
  }
}

}  // namespace
}  // namespace flexdem

namespace flexdem {
namespace {

// Two unbonded spheres overlapping by 0.2 um along x, with friction 0.5: moved across the normal
// by u along y, the contact sticks while S_t u < mu F_n and slides beyond. Sliding, the
// tangential load stays on the Coulomb cone whatever further slip is added, and the tangent
// leaves the shear spring out, as that derivative says; sticking, it keeps it.

}  // namespace
}  // namespace flexdem
