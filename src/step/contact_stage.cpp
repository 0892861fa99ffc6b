#include "step/contact_stage.hpp"

#include <algorithm>
#include <cmath>

#include "core/blocks.hpp"
#include "core/parallel.hpp"
#include "core/reduce.hpp"
#include "laws/hertz_mindlin.hpp"

namespace flexdem {

double contact_forces(const Model& m, State& s, Workspace& w, double dt) {
  const Particles& p = s.particles;
  Contacts& c = s.contacts;
  const std::size_t nc = c.size();
  w.contact_loads.resize(nc);
  w.contact_dissipated.resize(nc);
  if (nc == 0) return 0.0;  // bonded specimens often have none: skip the parallel regions
  PairLoads& L = w.contact_loads;
  const avec<double>& r = s.use_contact_radius ? p.contact_radius : p.radius;
  const bool core_on = s.use_contact_radius && m.core_repulsion_E_star_Pa > 0;
  const std::size_t nblocks = (nc + kPairBlock - 1) / kPairBlock;
  parallel::for_each_block(nblocks, [&](std::size_t blk) {
    const std::size_t k0 = blk * kPairBlock, k1 = std::min(nc, k0 + kPairBlock);
    for (std::size_t k = k0; k < k1; ++k) {
      const std::uint32_t i = c.i[k], j = c.j[k];
      const PairParams& pp = m.pp(p.material[i], p.material[j]);
      const laws::HertzMindlin::Params prm{pp.E_star_Pa, pp.G_star_Pa, pp.beta, pp.friction};
      const double m_eff = 1.0 / (p.inv_mass[i] + p.inv_mass[j]);
      const laws::HertzMindlin::Geometry g{p.x[j] - p.x[i],   p.y[j] - p.y[i],   p.z[j] - p.z[i],
                                           r[i],              r[j],              p.vx[j] - p.vx[i],
                                           p.vy[j] - p.vy[i], p.vz[j] - p.vz[i], p.wx[i],
                                           p.wy[i],           p.wz[i],           p.wx[j],
                                           p.wy[j],           p.wz[j],           m_eff};
      laws::HertzMindlin::History h{c.dtx[k], c.dty[k], c.dtz[k]};
      laws::HertzMindlin::Load out;
      laws::HertzMindlin::eval(g, prm, h, dt, out);
      c.dtx[k] = h.tx, c.dty[k] = h.ty, c.dtz[k] = h.tz;
      if (core_on) {
        // Generation only: elastic Hertz repulsion of the physical cores (see Model).
        const double dx = g.dx, dy = g.dy, dz = g.dz;
        const double dist = std::sqrt(dx * dx + dy * dy + dz * dz);
        const double ov = p.radius[i] + p.radius[j] - dist;
        if (ov > 0) {
          const double Rs = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
          const double f =
              laws::HertzMindlin::elastic_normal_force(m.core_repulsion_E_star_Pa, Rs, ov) / dist;
          out.fx += f * dx, out.fy += f * dy, out.fz += f * dz;
        }
      }
      double* sl = L.slot(k);
      sl[0] = out.mix, sl[1] = out.miy, sl[2] = out.miz;
      sl[3] = out.fx, sl[4] = out.fy, sl[5] = out.fz;
      sl[6] = out.mjx, sl[7] = out.mjy, sl[8] = out.mjz;
      w.contact_dissipated[k] = out.dissipated;
    }
  });
  const auto d = deterministic_sum<1>(nc, [&](std::size_t k, std::array<double, 1>& acc) {
    acc[0] += w.contact_dissipated[k];
  });
  return d[0];
}

}  // namespace flexdem
