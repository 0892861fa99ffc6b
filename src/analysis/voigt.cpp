#include "analysis/voigt.hpp"

#include <cmath>
#include <limits>
#include <utility>

#include "core/dense_lu.hpp"
#include "laws/hertz_mindlin.hpp"
#include "laws/bond_pair.hpp"
#include "neighbor/verlet_list.hpp"

namespace flexdem {

namespace {

/// First entry of M^-1 e_0, i.e. (M^-1)_00 (infinite where M is singular).
double inverse_00(const double (&M)[6][6]) {
  const double e0[6] = {1, 0, 0, 0, 0, 0};
  double x[6];
  if (!dense_solve<6>(M, e0, x)) return std::numeric_limits<double>::infinity();
  return x[0];
}

constexpr int kPair[6][2] = {{0, 0}, {1, 1}, {2, 2}, {1, 2}, {0, 2}, {0, 1}};

void add_pair(double Kn, double Kt, double L, const double n[3], double (&C)[6][6]) {
  auto d = [](int a, int b) { return a == b ? 1.0 : 0.0; };
  for (int p = 0; p < 6; ++p)
    for (int q = 0; q < 6; ++q) {
      const int i = kPair[p][0], j = kPair[p][1], k = kPair[q][0], l = kPair[q][1];
      const double nnnn = n[i] * n[j] * n[k] * n[l];
      const double T = 0.25 * (d(i, k) * n[j] * n[l] + d(i, l) * n[j] * n[k] +
                               d(j, k) * n[i] * n[l] + d(j, l) * n[i] * n[k]);
      C[p][q] += L * L * (Kn * nnnn + Kt * (T - nnnn));
    }
}

}  // namespace

VoigtBound voigt_bound(const Model& m, const State& s, double V) {
  const Particles& p = s.particles;
  double C[6][6] = {};
  avec<std::uint32_t> bi, bj;  // the intact bonds' pairs, excluded from the contacts below
  s.bonds.for_each([&](const auto& b) {
    using L = typename std::decay_t<decltype(b)>::Law;
    const typename L::Context x = L::context(m, L::cache(b));
    for (std::size_t k = 0; k < b.size(); ++k) {
      if (!b.intact[k]) continue;  // a broken bond's pair is an ordinary contact (spec §8)
      bi.push_back(b.i[k]), bj.push_back(b.j[k]);
      const auto i = b.i[k], j = b.j[k];
      const Vec3 dv = p.pos(j) - p.pos(i);
      const double L_ = norm(dv);
      const double n[3] = {dv.x / L_, dv.y / L_, dv.z / L_};
      // The law's tangent springs: normal and shear, with any contact part (the parallel
      // bond's Hertz stiffness where the physical radii overlap).
      const laws::PairSprings sp =
          L::tangent_springs_at(b.col, k, p.radius[i] + p.radius[j] - L_, x);
      add_pair(sp.normal, sp.shear, L_, n, C);
    }
  });
  // Unbonded pairs whose physical radii overlap: Hertz normal stiffness.
  Partners bonded = build_partners(p.size(), bi, bj, p.id);
  Contacts c;
  verlet_rebuild(p, bonded, 1e-12, false, c);
  for (std::size_t k = 0; k < c.size(); ++k) {
    const auto i = c.i[k], j = c.j[k];
    const Vec3 dv = p.pos(j) - p.pos(i);
    const double L = norm(dv);
    const double ov = p.radius[i] + p.radius[j] - L;
    if (ov <= 0) continue;
    const double n[3] = {dv.x / L, dv.y / L, dv.z / L};
    const double Rs = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
    add_pair(laws::HertzMindlin::normal_stiffness(m.pp(p.material[i], p.material[j]).E_star_Pa, Rs,
                                                  ov),
             0.0, L, n, C);
  }
  VoigtBound out;
  double M[6][6];
  // In Voigt form with engineering shear strains (e = xx, yy, zz, 2yz, 2xz, 2xy) the stiffness
  // matrix entries are the tensor components C_ijkl themselves, and S = M^-1 has S_11 = 1/E_x.
  for (int r = 0; r < 6; ++r)
    for (int q = 0; q < 6; ++q) {
      M[r][q] = C[r][q] / V;
      out.C[static_cast<std::size_t>(r)][static_cast<std::size_t>(q)] = C[r][q] / V;
    }
  out.E_x_Pa = 1.0 / inverse_00(M);
  return out;
}

}  // namespace flexdem
