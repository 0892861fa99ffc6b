#include "analysis/voigt.hpp"

#include <cmath>
#include <numbers>

#include <Eigen/Dense>

#include "neighbor/verlet_list.hpp"

namespace flexdem {

namespace {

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
  const Bonds& b = s.bonds;
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (!b.intact[k]) continue;
    const auto i = b.i[k], j = b.j[k];
    const Vec3 dv = p.pos(j) - p.pos(i);
    const double L = norm(dv);
    const double n[3] = {dv.x / L, dv.y / L, dv.z / L};
    const double A = std::numbers::pi * b.rb[k] * b.rb[k];
    double Kn = b.kn[k] * A;
    const double ov = p.radius[i] + p.radius[j] - L;
    if (m.bond_hertz && ov > 0) {
      const double Rs = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
      Kn += 2.0 * m.pp(p.material[i], p.material[j]).E_star_Pa * std::sqrt(Rs * ov);
    }
    add_pair(Kn, b.kt[k] * A, L, n, C);
  }
  // Unbonded pairs whose physical radii overlap: Hertz normal stiffness.
  Partners bonded = build_partners(p.size(), b.i, b.j, p.id);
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
    add_pair(2.0 * m.pp(p.material[i], p.material[j]).E_star_Pa * std::sqrt(Rs * ov), 0.0, L, n, C);
  }
  VoigtBound out;
  Eigen::Matrix<double, 6, 6> M;
  // In Voigt form with engineering shear strains (e = xx, yy, zz, 2yz, 2xz, 2xy) the stiffness
  // matrix entries are the tensor components C_ijkl themselves, and S = M^-1 has S_11 = 1/E_x.
  for (int r = 0; r < 6; ++r)
    for (int q = 0; q < 6; ++q) {
      M(r, q) = C[r][q] / V;
      out.C[static_cast<std::size_t>(r)][static_cast<std::size_t>(q)] = C[r][q] / V;
    }
  const Eigen::Matrix<double, 6, 6> S = M.fullPivLu().inverse();
  out.E_x_Pa = 1.0 / S(0, 0);
  return out;
}

}  // namespace flexdem
