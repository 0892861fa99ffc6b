#pragma once
// Tangent stiffness of a pair of spheres joined at one point by springs: the 12 x 12 block that
// the quasi-static solver assembles (spec §9), shared by the bond and contact laws.
//
// Generalised displacement of the pair q = (u_i, θ_i, u_j, θ_j) [m, rad], loads
// f = (F_i, M_i, F_j, M_j) [N, N m]. With unit normal n (i -> j) and arms l_i, l_j from the
// centres to the spring point, the relative displacement of that point is
//   du = B q,  B = [-I, l_i [n]x, I, l_j [n]x]      ([n]x v = n x v),
// and the relative rotation is dθ = C q, C = [0, -I, 0, I]. Springs
//   K_u = k_n n nᵀ + k_s (I - n nᵀ)   [N/m],    K_θ = k_twist n nᵀ + k_bend (I - n nᵀ)   [N m/rad]
// resist them: F_j = -K_u du, and the moment -K_θ dθ acts on j (its negative on i). The force
// acts at the spring point, so M_i, M_j also get a_i x F_i, a_j x F_j with a = ±l n; these are
// exactly -Bᵀ K_u B q. Hence df = -K dq with
//   K = Bᵀ K_u B + Cᵀ K_θ C,
// symmetric, positive semi-definite, and zero on the six rigid-body motions of the pair when
// l_i + l_j is the centre distance. This is the material tangent at the current configuration:
// the rotation of loads already carried (Potyondy & Cundall's step 1) is a second-order term and
// is left out, which is exact for the first increment from a stress-free state.
#include <array>

namespace flexdem::laws {

/// Spring constants of a pair point: normal and shear [N/m], twisting and bending [N m/rad].
struct PairSprings {
  double normal, shear, twist, bend;
};

/// One pair point in the form the tangent is made from: unit normal n (i -> j), arms li, lj [m]
/// and the springs. 72 bytes where the expanded 12 x 12 block takes 1152: the quasi-static
/// solver keeps its pairs in this form and expands a block only where it adds it into a matrix.
struct PairPoint {
  double n[3];
  double li, lj;
  PairSprings k;
};

namespace detail {
// B (3 x 12), C (3 x 12) and K_u B, K_θ C of the formula above, shared by the whole block and
// its 6 x 6 parts, so that both give the same bits.
struct PairTangentParts {
  double B[3][12] = {}, C[3][12] = {}, KB[3][12], KC[3][12];
  PairTangentParts(const double (&n)[3], double li, double lj, const PairSprings& k) {
    double Ku[3][3], Kt[3][3];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        const double nn = n[a] * n[b], d = a == b ? 1.0 : 0.0;
        Ku[a][b] = k.normal * nn + k.shear * (d - nn);
        Kt[a][b] = k.twist * nn + k.bend * (d - nn);
      }
    const double X[3][3] = {{0, -n[2], n[1]}, {n[2], 0, -n[0]}, {-n[1], n[0], 0}};  // [n]x
    for (int a = 0; a < 3; ++a) {
      B[a][a] = -1.0, B[a][6 + a] = 1.0;
      for (int b = 0; b < 3; ++b) B[a][3 + b] = li * X[a][b], B[a][9 + b] = lj * X[a][b];
      C[a][3 + a] = -1.0, C[a][9 + a] = 1.0;
    }
    for (int a = 0; a < 3; ++a)
      for (int q = 0; q < 12; ++q) {
        KB[a][q] = Ku[a][0] * B[0][q] + Ku[a][1] * B[1][q] + Ku[a][2] * B[2][q];
        KC[a][q] = Kt[a][0] * C[0][q] + Kt[a][1] * C[1][q] + Kt[a][2] * C[2][q];
      }
  }
  double at(int p, int q) const {
    return B[0][p] * KB[0][q] + B[1][p] * KB[1][q] + B[2][p] * KB[2][q] + C[0][p] * KC[0][q] +
           C[1][p] * KC[1][q] + C[2][p] * KC[2][q];
  }
};
}  // namespace detail

/// K [12][12] for unit normal n, arms li, lj [m] and springs k (see above).
inline void pair_tangent(const double (&n)[3], double li, double lj, const PairSprings& k,
                         double (&K)[12][12]) {
  const detail::PairTangentParts t(n, li, lj, k);
  for (int p = 0; p < 12; ++p)
    for (int q = 0; q < 12; ++q) K[p][q] = t.at(p, q);
}
inline void pair_tangent(const PairPoint& pt, double (&K)[12][12]) {
  pair_tangent(pt.n, pt.li, pt.lj, pt.k, K);
}
/// The 6 x 6 part K[6 side .., 6 other ..] of the block (side, other: 0 for i, 1 for j), the same
/// bits as in the whole block.
inline void pair_tangent_part(const PairPoint& pt, int side, int other, double (&K)[6][6]) {
  const detail::PairTangentParts t(pt.n, pt.li, pt.lj, pt.k);
  for (int p = 0; p < 6; ++p)
    for (int q = 0; q < 6; ++q) K[p][q] = t.at(6 * side + p, 6 * other + q);
}

/// The traces of end i's diagonal 3 x 3 blocks, K[0..3][0..3] (translation) and K[3..6][3..6]
/// (rotation), without the block: with |n| = 1,
///   tr K_u = k_n + 2 k_s,
///   tr(l_i^2 [n]x^T K_u [n]x + K_θ) = 2 l_i^2 k_s + k_twist + 2 k_bend,
/// since [n]x^T [n]x = I - n nᵀ and [n]x n = 0. The solver's ground stiffness and its residual
/// scale are the mean of these over the pairs (quasi_static/newton.cpp, tests_virtual/
/// bending_static.cpp); expanding each pair's part for them was most of the 2.2 s an increment
/// outside the solver at 10^6 particles (session 15, FLEXDEM_NEWTON_DEBUG).
inline void pair_tangent_traces(const PairPoint& pt, double& translational, double& rotational) {
  translational = pt.k.normal + 2.0 * pt.k.shear;
  rotational = 2.0 * pt.li * pt.li * pt.k.shear + pt.k.twist + 2.0 * pt.k.bend;
}

}  // namespace flexdem::laws
