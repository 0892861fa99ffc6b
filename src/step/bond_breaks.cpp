#include "step/bond_breaks.hpp"

#include <cmath>

#include "core/blocks.hpp"
#include "step/workspace.hpp"

namespace flexdem {

namespace {
template <class L, class W>
void break_table(State& s, BondTable<L>& b, W& w, std::vector<BondBreak>& breaks) {
  if (!w.failure) return;
  const Particles& p = s.particles;
  const std::size_t nb = b.size();
  for (std::size_t blk = 0; blk < w.block_pending.size(); ++blk) {
    if (!w.block_pending[blk]) continue;
    const std::size_t k1 = std::min(nb, (blk + 1) * kPairBlock);
    for (std::size_t k = blk * kPairBlock; k < k1; ++k) {
      if (!w.pending[k] || !b.intact[k]) continue;
      const laws::FailureMeasures fm = L::failure_measures_at(b.col, k);
      BondBreak r;
      r.step = s.step, r.time_s = s.time_s, r.id_i = b.id_i[k], r.id_j = b.id_j[k];
      r.law = L::name, r.bond = k;
      const Vec3 at = bond_point(p, b.i[k], b.j[k]);
      r.x = at.x, r.y = at.y, r.z = at.z;
      r.mode = static_cast<laws::BondFailure>(w.pending[k]);
      r.sigma_max_Pa = fm.normal, r.tau_max_Pa = fm.shear;
      r.energy_J = L::spring_energy_at(b.col, k);
      b.intact[k] = 0;
      s.energy.fracture += r.energy_J;
      breaks.push_back(r);
    }
  }
}
}  // namespace

Vec3 bond_point(const Particles& p, std::uint32_t i, std::uint32_t j) {
  const double dx = p.x[j] - p.x[i], dy = p.y[j] - p.y[i], dz = p.z[j] - p.z[i];
  const double dist = std::sqrt(dx * dx + dy * dy + dz * dz);
  double li = 0, lj = 0;
  laws::bond_arms(dist, p.radius[i], p.radius[j], li, lj);
  const double f = li / dist;
  return {p.x[i] + f * dx, p.y[i] + f * dy, p.z[i] + f * dz};
}

std::size_t break_bonds(const Model& m, State& s, Workspace& w) {
  (void)m;
  w.breaks.clear();
  for_each_bond_table(s.bonds, w.bonds,
                      [&](auto& b, auto& bw) { break_table(s, b, bw, w.breaks); });
  return w.breaks.size();
}

}  // namespace flexdem
