// The laws' own tangent stiffness (laws/pair_stiffness.hpp): the 12 x 12 block of a parallel bond
// and of a Hertz–Mindlin contact. Checked against the laws' own force evaluation (one step of the
// incremental bond law from a stress-free state is exactly linear), against the Hertz force by
// finite differences, and for the structure every stiffness block must have: symmetry, positive
// semi-definiteness and the six rigid-body motions of the pair in its null space.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "laws/hertz_mindlin.hpp"
#include "laws/parallel_bond.hpp"

namespace flexdem {
namespace {

using laws::HertzMindlin;
using laws::ParallelBond;
using Mat12 = Eigen::Matrix<double, 12, 12>;
using Vec12 = Eigen::Matrix<double, 12, 1>;

Mat12 to_eigen(const double (&K)[12][12]) {
  Mat12 M;
  for (int p = 0; p < 12; ++p)
    for (int q = 0; q < 12; ++q) M(p, q) = K[p][q];
  return M;
}

// A bond of two unequal spheres along an oblique normal, with a 3 µm gap.
struct Pair {
  double ri = 14e-6, rj = 9e-6, gap = 3e-6;
  double n[3];
  double dist, li, lj;
  ParallelBond::Params prm{1e15, 1e15 / 1.16, 11e-6, 0.0};
  Pair() {
    const double v[3] = {0.3, -0.5, 0.81};
    const double L = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int a = 0; a < 3; ++a) n[a] = v[a] / L;
    dist = ri + rj + gap;
    ParallelBond::arms(dist, ri, rj, li, lj);
  }
};

// Loads of one step of the law from zero history: the generalised displacement q = (u_i, θ_i,
// u_j, θ_j) enters as velocities over dt = 1 s with the positions held (so n does not turn).
Vec12 bond_loads(const Pair& P, const Vec12& q) {
  ParallelBond::Geometry g{P.dist * P.n[0], P.dist * P.n[1], P.dist * P.n[2], P.ri, P.rj,
                           q[6] - q[0], q[7] - q[1], q[8] - q[2],
                           q[3], q[4], q[5], q[9], q[10], q[11]};
  ParallelBond::History h{0, 0, 0, 0, 0, 0, 0, 0, P.n[0], P.n[1], P.n[2]};
  ParallelBond::Load L;
  ParallelBond::eval(g, P.prm, h, 1.0, L);
  Vec12 f;
  f << -L.fx, -L.fy, -L.fz, L.mix, L.miy, L.miz, L.fx, L.fy, L.fz, L.mjx, L.mjy, L.mjz;
  return f;
}

TEST(TangentStiffness, parallel_bond_block_reproduces_one_step_of_the_law_from_rest) {
  const Pair P;
  double K[12][12];
  ParallelBond::tangent_stiffness(P.n, P.li, P.lj, P.prm, -P.gap, K);
  const Mat12 M = to_eigen(K);
  // Every unit generalised displacement, scaled to a small physical size (1 nm, 1e-4 rad).
  for (int c = 0; c < 12; ++c) {
    Vec12 q = Vec12::Zero();
    q[c] = (c % 6) < 3 ? 1e-9 : 1e-4;
    const Vec12 f = bond_loads(P, q);
    const Vec12 want = -M * q;
    const double scale = want.cwiseAbs().maxCoeff();
    ASSERT_GT(scale, 0.0) << "column " << c;
    EXPECT_LT((f - want).cwiseAbs().maxCoeff(), 1e-12 * scale) << "column " << c;
  }
}

TEST(TangentStiffness, parallel_bond_block_is_symmetric_semidefinite_with_six_rigid_modes) {
  const Pair P;
  double K[12][12];
  ParallelBond::tangent_stiffness(P.n, P.li, P.lj, P.prm, -P.gap, K);
  const Mat12 M = to_eigen(K);
  const double big = M.cwiseAbs().maxCoeff();
  EXPECT_LT((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-14 * big);
  // Eigenvalues of the block in consistent units: rotations measured as arc lengths at the
  // centre distance (q' = (u, d θ)), else the bending springs (N m/rad) would sit next to the
  // axial one (N/m) at 1e-11 of it, below the rounding of the zero modes.
  Vec12 dscale;
  for (int k = 0; k < 12; ++k) dscale[k] = (k % 6) < 3 ? 1.0 : 1.0 / P.dist;
  const Mat12 Ms = dscale.asDiagonal() * M * dscale.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Mat12> es(Ms);
  const auto ev = es.eigenvalues();  // ascending
  for (int k = 0; k < 6; ++k) EXPECT_LT(std::fabs(ev[k]), 1e-10 * ev[11]) << "eigenvalue " << k;
  for (int k = 6; k < 12; ++k) EXPECT_GT(ev[k], 1e-8 * ev[11]) << "eigenvalue " << k;
  // Rigid translation and rigid rotation about any point (here centre i): no load.
  const double xj[3] = {P.dist * P.n[0], P.dist * P.n[1], P.dist * P.n[2]};
  for (int a = 0; a < 3; ++a) {
    Vec12 t = Vec12::Zero();
    t[a] = t[6 + a] = 1.0;
    EXPECT_LT((M * t).norm(), 1e-12 * big) << "translation " << a;
    double w[3] = {0, 0, 0};
    w[a] = 1.0;
    Vec12 r = Vec12::Zero();
    r[3 + a] = r[9 + a] = 1.0;  // both spheres turn by w
    r[6] = w[1] * xj[2] - w[2] * xj[1], r[7] = w[2] * xj[0] - w[0] * xj[2],
    r[8] = w[0] * xj[1] - w[1] * xj[0];  // u_j = w x (x_j - x_i)
    EXPECT_LT((M * r).norm(), 1e-12 * big * P.dist) << "rotation " << a;
  }
}

TEST(TangentStiffness, parallel_bond_axial_entry_is_kn_A_plus_the_hertz_stiffness) {
  Pair P;
  P.prm.hertz_k = ParallelBond::hertz_coefficient(1.9e11, P.ri * P.rj / (P.ri + P.rj));
  const double A = std::acos(-1.0) * P.prm.rb * P.prm.rb;
  double K[12][12];
  // Apart: the springs alone. Stretching along n: n^T K_jj n = kn A.
  ParallelBond::tangent_stiffness(P.n, P.li, P.lj, P.prm, -P.gap, K);
  double axial = 0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) axial += P.n[a] * K[6 + a][6 + b] * P.n[b];
  EXPECT_NEAR(axial, P.prm.kn * A, 1e-12 * P.prm.kn * A);
  // Overlapping by ov: plus dF/d(ov) of the Hertz force, checked by a central difference.
  const double ov = 0.2e-6, h = 1e-12;
  const double dF = (ParallelBond::hertz_force(P.prm, ov + h) - ParallelBond::hertz_force(P.prm, ov - h)) / (2 * h);
  EXPECT_NEAR(ParallelBond::hertz_stiffness(P.prm, ov), dF, 1e-6 * dF);
  ParallelBond::tangent_stiffness(P.n, P.li, P.lj, P.prm, ov, K);
  axial = 0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) axial += P.n[a] * K[6 + a][6 + b] * P.n[b];
  EXPECT_NEAR(axial, P.prm.kn * A + dF, 1e-6 * (P.prm.kn * A + dF));
}

TEST(TangentStiffness, hertz_mindlin_block_matches_the_contact_force_increments) {
  // Frictional contact at overlap dn, first step from rest (no tangential history): a small
  // normal approach changes the normal force by S_n dn, a small tangential slide by S_t dt.
  const double ri = 12e-6, rj = 15e-6, dn = 0.1e-6;
  const HertzMindlin::Params prm{1.2e11, 4.6e10, 0.0, 0.5};  // no damping
  const double n[3] = {0.0, 0.6, 0.8};
  double K[12][12];
  HertzMindlin::tangent_stiffness(n, ri, rj, dn, prm, K);
  const Mat12 M = to_eigen(K);
  const double dist = ri + rj - dn;
  auto loads = [&](double approach, const double (&slide)[3]) {
    // approach: j moves towards i along -n; slide: relative velocity over dt = 1 s.
    const double d = dist - approach;
    HertzMindlin::Geometry g{d * n[0], d * n[1], d * n[2], ri, rj, slide[0], slide[1], slide[2],
                             0, 0, 0, 0, 0, 0, 1e-9};
    HertzMindlin::History h{0, 0, 0};
    HertzMindlin::Load L;
    HertzMindlin::eval(g, prm, h, 1.0, L);
    return Eigen::Vector3d(L.fx, L.fy, L.fz);
  };
  const double zero[3] = {0, 0, 0};
  const double e = 1e-13;
  const Eigen::Vector3d f0 = loads(0, zero);
  const Eigen::Vector3d fa = loads(e, zero);
  // Normal: dF_j = S_n e along n (pushed apart); K_jj n n = S_n.
  const Eigen::Vector3d nn(n[0], n[1], n[2]);
  const double Sn = (fa - f0).dot(nn) / e;
  EXPECT_NEAR(nn.dot(M.block<3, 3>(6, 6) * nn), Sn, 1e-5 * Sn);
  // Tangential along t = (1, 0, 0) (perpendicular to n): F_t = -S_t * slide.
  const double s[3] = {1e-12, 0, 0};
  const double St = -(loads(0, s) - f0).x() / s[0];
  EXPECT_NEAR(M(6, 6), St, 1e-9 * St);
  EXPECT_NEAR(St, HertzMindlin::tangential_stiffness(prm.G_star, ri * rj / (ri + rj), dn), 1e-9 * St);
  // Symmetric and translation-free.
  EXPECT_LT((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-14 * M.cwiseAbs().maxCoeff());
  Vec12 t = Vec12::Zero();
  t[1] = t[7] = 1.0;
  EXPECT_LT((M * t).norm(), 1e-12 * M.cwiseAbs().maxCoeff());
}

// The quasi-static solver keeps each pair as a PairPoint and expands a 6 x 6 part of its block
// where it fills a matrix row (quasi_static/tangent_matrix.cpp): every part must be the block's
// own entries, bit for bit, so that the matrix does not depend on which way it was filled.
TEST(TangentStiffness, every_6x6_part_of_a_pair_point_has_the_bits_of_its_whole_block) {
  const Pair P;
  const laws::PairPoint pt{{P.n[0], P.n[1], P.n[2]}, P.li, P.lj,
                           laws::PairSprings{3.1e4, 1.7e4, 2.3e-7, 4.9e-7}};
  double K[12][12];
  laws::pair_tangent(pt, K);
  double nonzero = 0;
  for (int side = 0; side < 2; ++side)
    for (int other = 0; other < 2; ++other) {
      double part[6][6];
      laws::pair_tangent_part(pt, side, other, part);
      for (int p = 0; p < 6; ++p)
        for (int q = 0; q < 6; ++q) {
          EXPECT_EQ(part[p][q], K[6 * side + p][6 * other + q]) << side << other << p << q;
          nonzero += part[p][q] != 0.0;
        }
    }
  EXPECT_GT(nonzero, 100);  // the comparison is not one of zeros
}

// The closed-form traces of end i's diagonal blocks (laws::pair_tangent_traces) are those of the
// expanded part, for a bond's springs and for a contact's (no twist or bending).
TEST(TangentStiffness, traces_of_the_diagonal_blocks_are_those_of_the_expanded_part) {
  const Pair P;
  for (const laws::PairSprings k :
       {laws::PairSprings{3.1e4, 1.7e4, 2.3e-7, 4.9e-7}, laws::PairSprings{5.3e4, 4.1e4, 0.0, 0.0}}) {
    const laws::PairPoint pt{{P.n[0], P.n[1], P.n[2]}, P.li, P.lj, k};
    double part[6][6];
    laws::pair_tangent_part(pt, 0, 0, part);
    double t = 0, r = 0;
    laws::pair_tangent_traces(pt, t, r);
    EXPECT_NEAR(t, part[0][0] + part[1][1] + part[2][2], 1e-14 * t);
    EXPECT_NEAR(r, part[3][3] + part[4][4] + part[5][5], 1e-14 * r);
    EXPECT_GT(r, k.twist + 2.0 * k.bend);  // the arm's share is there
  }
}

}  // namespace
}  // namespace flexdem
