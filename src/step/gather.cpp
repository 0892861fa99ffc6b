#include "step/gather.hpp"

#include "core/reduce.hpp"

namespace flexdem {

namespace {
inline void add_loads(const Partners& pt, const PairLoads& L, std::size_t a, double& fx,
                      double& fy, double& fz, double& mx, double& my, double& mz) {
  for (std::uint32_t k = pt.offset[a]; k < pt.offset[a + 1]; ++k) {
    // entry = 2 * pair + side; side 1 (particle is j) takes +F, side 0 takes -F.
    const std::uint32_t e = pt.entry[k], side = e & 1u;
    const double* v = L.slot(e >> 1);
    const double sg = side ? 1.0 : -1.0;
    const double* mv = v + 3 + 3 * side;
    fx += sg * v[0], fy += sg * v[1], fz += sg * v[2];
    mx += mv[0], my += mv[1], mz += mv[2];
  }
}
}  // namespace

void gather_pair_loads(Particles& p, const Workspace& w) {
  const std::size_t n = p.size();
  const bool bonds = !w.bond_partners.offset.empty();
  const bool contacts = !w.contact_partners.offset.empty();
#pragma omp parallel for schedule(static)
  for (std::size_t a = 0; a < n; ++a) {
    double fx = 0, fy = 0, fz = 0, mx = 0, my = 0, mz = 0;
    if (bonds) add_loads(w.bond_partners, w.bond_loads, a, fx, fy, fz, mx, my, mz);
    if (contacts) add_loads(w.contact_partners, w.contact_loads, a, fx, fy, fz, mx, my, mz);
    p.fx[a] = fx, p.fy[a] = fy, p.fz[a] = fz;
    p.tx[a] = mx, p.ty[a] = my, p.tz[a] = mz;
  }
}

DampingEnergy apply_damping_and_constraints(const Model& m, State& s) {
  Particles& p = s.particles;
  const double g = m.viscous_damping_per_s, dt = m.dt_s;
  const auto r = deterministic_sum<2>(p.size(), [&](std::size_t a, std::array<double, 2>& acc) {
    if (p.motion[a] == Motion::prescribed) {
      // The constraint supplies -F to keep v fixed; its power is -F.v.
      acc[1] -= (p.fx[a] * p.vx[a] + p.fy[a] * p.vy[a] + p.fz[a] * p.vz[a] + p.tx[a] * p.wx[a] +
                 p.ty[a] * p.wy[a] + p.tz[a] * p.wz[a]) *
                dt;
      return;
    }
    if (g <= 0) return;
    const double m_ = 1.0 / p.inv_mass[a], I = 1.0 / p.inv_inertia[a];
    p.fx[a] -= g * m_ * p.vx[a], p.fy[a] -= g * m_ * p.vy[a], p.fz[a] -= g * m_ * p.vz[a];
    p.tx[a] -= g * I * p.wx[a], p.ty[a] -= g * I * p.wy[a], p.tz[a] -= g * I * p.wz[a];
    acc[0] += g *
              (m_ * (p.vx[a] * p.vx[a] + p.vy[a] * p.vy[a] + p.vz[a] * p.vz[a]) +
               I * (p.wx[a] * p.wx[a] + p.wy[a] * p.wy[a] + p.wz[a] * p.wz[a])) *
              dt;
  });
  return {r[0], r[1]};
}

}  // namespace flexdem
