#include "step/bond_breaks.hpp"

#include <cmath>

#include "core/blocks.hpp"
#include "step/workspace.hpp"

namespace flexdem {

std::size_t break_bonds(const Model& m, State& s, Workspace& w) {
  (void)m;
  w.breaks.clear();
  Bonds& b = s.bonds;
  const Particles& p = s.particles;
  using L = Bonds::Law;
  const std::size_t nb = b.size();
  for (std::size_t blk = 0; blk < w.block_pending.size(); ++blk) {
    if (!w.block_pending[blk]) continue;
    const std::size_t k1 = std::min(nb, (blk + 1) * kPairBlock);
    for (std::size_t k = blk * kPairBlock; k < k1; ++k) {
      if (!w.bond_pending[k] || !b.intact[k]) continue;
      const L::Params prm = L::params_at(b.col, k);
      const L::History h = L::history_at(b.col, k);
      const L::RimStress rs = L::rim_stress(prm, h);
      const std::uint32_t i = b.i[k], j = b.j[k];
      const double dx = p.x[j] - p.x[i], dy = p.y[j] - p.y[i], dz = p.z[j] - p.z[i];
      const double dist = std::sqrt(dx * dx + dy * dy + dz * dz);
      double li = 0, lj = 0;
      L::arms(dist, p.radius[i], p.radius[j], li, lj);
      const double f = li / dist;
      BondBreak r;
      r.step = s.step, r.time_s = s.time_s, r.id_i = b.id_i[k], r.id_j = b.id_j[k], r.bond = k;
      r.x = p.x[i] + f * dx, r.y = p.y[i] + f * dy, r.z = p.z[i] + f * dz;
      r.mode = static_cast<L::Failure>(w.bond_pending[k]);
      r.sigma_max_Pa = rs.sigma_max, r.tau_max_Pa = rs.tau_max;
      r.energy_J = L::energy(prm, h);
      b.intact[k] = 0;
      s.energy.fracture += r.energy_J;
      w.breaks.push_back(r);
    }
  }
  return w.breaks.size();
}

}  // namespace flexdem
