#pragma once
// The contact stage (spec §2): one generic loop that drives a contact law over the Verlet
// candidate pairs (laws/contact_pair.hpp says what the law provides), per pair into per-pair-end
// slots (step/workspace.hpp, PairLoads) that the gather sums in partner-id order; a law that
// offers a lean elastic frictionless evaluation gets a vectorised loop writing forces only
// (Workspace::contact_forces) when every pair of the model is so. Work is cut into fixed blocks
// (kPairBlock) independent of the thread count. The engine's law is Hertz–Mindlin
// (contact_forces).
#include <algorithm>
#include <cmath>
#include <type_traits>

#include "core/blocks.hpp"
#include "core/model.hpp"
#include "core/parallel.hpp"
#include "core/reduce.hpp"
#include "core/state.hpp"
#include "laws/contact_pair.hpp"
#include "laws/hertz_mindlin.hpp"
#include "step/workspace.hpp"

namespace flexdem {

/// Generation only: the elastic Hertz repulsion of physical cores of radii ri, rj [m] at centre
/// distance dist [m] (see Model, core_repulsion_E_star_Pa). True when they overlap; then the force
/// on j is f d, d = x_j - x_i. Branch-free (the overlap clamped at 0 where there is none), so that
/// both contact loops use it, the lean one vectorised.
inline bool core_repulsion(double E_star, double ri, double rj, double dist, double& f) {
  const double ov = ri + rj - dist;
  const double Rs = ri * rj / (ri + rj);
  f = laws::HertzMindlin::elastic_normal_force(E_star, Rs, std::max(ov, 0.0)) / dist;
  return ov > 0;
}

/// Contact law C over the Verlet candidate pairs, by a step of dt (0: loads without advancing
/// history); writes w.contact_loads and w.contact_dissipated, or, when every pair is elastic and
/// frictionless, w.contact_forces only (w.contact_forces_only). Returns the energy dissipated in
/// the step [J] (deterministic sum).
template <class C>
double contact_stage(const Model& m, State& s, Workspace& w, double dt) {
  const Particles& p = s.particles;
  Contacts& c = s.contacts;
  const std::size_t nc = c.size();
  w.contact_forces_only = false;
  if (nc == 0) {  // bonded specimens often have none: skip the parallel regions
    w.contact_loads.resize(0), w.contact_dissipated.resize(0);
    return 0.0;
  }
  PairLoads& L = w.contact_loads;
  const avec<double>& r = s.use_contact_radius ? p.contact_radius : p.radius;
  const bool core_on = s.use_contact_radius && m.core_repulsion_E_star_Pa > 0;
  const std::size_t nblocks = (nc + kPairBlock - 1) / kPairBlock;
  if constexpr (requires(const typename C::Params& q) { C::is_elastic_frictionless(q); }) {
    // Every pair of the model elastic and frictionless (the generator's compaction): the law's
    // lean evaluation, forces only (the moments are zero, the gather takes them as such), the
    // history stays zero and nothing is dissipated.
    const bool lean = std::all_of(m.particle_pairs.begin(), m.particle_pairs.end(),
                                  [](const auto& pp) {
                                    return C::is_elastic_frictionless(C::params(pp));
                                  });
    w.contact_forces_only = lean;
    if (lean) {
      w.contact_forces.resize(3 * nc);
      // The history of an elastic frictionless pair is zero (eval's too): written once, and
      // skipped while the list is known to hold only zeros (Contacts::history_zero).
      if (!c.history_zero) {
        parallel::for_each_block(nblocks, [&](std::size_t blk) {
          const std::size_t k0 = blk * kPairBlock, k1 = std::min(nc, k0 + kPairBlock);
          std::fill(c.dtx.begin() + k0, c.dtx.begin() + k1, 0.0);
          std::fill(c.dty.begin() + k0, c.dty.begin() + k1, 0.0);
          std::fill(c.dtz.begin() + k0, c.dtz.begin() + k1, 0.0);
        });
        c.history_zero = true;
      }
      // One material (every compaction): its parameters once, and the loop vectorises.
      const bool one = m.materials.size() == 1;
      const typename C::Params prm0 = C::params(m.pp(0, 0));
      const double Ec = m.core_repulsion_E_star_Pa;
      // The loop once per case, with the case known at compile time: no branch in the loop.
      auto run = [&](auto one_material, auto cores) {
        parallel::for_each_block(nblocks, [&](std::size_t blk) {
          const std::size_t k0 = blk * kPairBlock, k1 = std::min(nc, k0 + kPairBlock);
          // Restrict pointers in the loop's own scope, so that the loop vectorises.
          double* __restrict F = w.contact_forces.data();
          const std::uint32_t *__restrict ci = c.i.data(), *__restrict cj = c.j.data();
          const double *__restrict x = p.x.data(), *__restrict y = p.y.data(),
                       *__restrict z = p.z.data(), *__restrict rr = r.data(),
                       *__restrict rc = p.radius.data();
          const std::uint16_t* __restrict mat = p.material.data();
#pragma omp simd
          for (std::size_t k = k0; k < k1; ++k) {
            const std::uint32_t i = ci[k], j = cj[k];
            const double dx = x[j] - x[i], dy = y[j] - y[i], dz = z[j] - z[i];
            double dist, fx, fy, fz;  // f = 0 where the pair does not touch
            if constexpr (one_material)
              C::eval_elastic_frictionless(dx, dy, dz, rr[i], rr[j], prm0, dist, fx, fy, fz);
            else
              C::eval_elastic_frictionless(dx, dy, dz, rr[i], rr[j],
                                           C::params(m.pp(mat[i], mat[j])), dist, fx, fy, fz);
            if constexpr (cores) {
              double f;
              const bool core = core_repulsion(Ec, rc[i], rc[j], dist, f);
              fx = core ? fx + f * dx : fx;
              fy = core ? fy + f * dy : fy;
              fz = core ? fz + f * dz : fz;
            }
            F[3 * k] = fx, F[3 * k + 1] = fy, F[3 * k + 2] = fz;
          }
        });
      };
      using T = std::true_type;
      using N = std::false_type;
      if (one) core_on ? run(T{}, T{}) : run(T{}, N{});
      else core_on ? run(N{}, T{}) : run(N{}, N{});
      return 0.0;
    }
  }
  w.contact_loads.resize(nc);
  w.contact_dissipated.resize(nc);
  c.history_zero = false;  // the law stores its history below
  parallel::for_each_block(nblocks, [&](std::size_t blk) {
    const std::size_t k0 = blk * kPairBlock, k1 = std::min(nc, k0 + kPairBlock);
    for (std::size_t k = k0; k < k1; ++k) {
      const std::uint32_t i = c.i[k], j = c.j[k];
      const typename C::Params prm = C::params(m.pp(p.material[i], p.material[j]));
      const double m_eff = 1.0 / (p.inv_mass[i] + p.inv_mass[j]);
      const laws::ContactGeometry g{p.x[j] - p.x[i],   p.y[j] - p.y[i],   p.z[j] - p.z[i],
                                    r[i],              r[j],              p.vx[j] - p.vx[i],
                                    p.vy[j] - p.vy[i], p.vz[j] - p.vz[i], p.wx[i],
                                    p.wy[i],           p.wz[i],           p.wx[j],
                                    p.wy[j],           p.wz[j],           m_eff};
      typename C::History h = C::history_at(c, k);
      laws::ContactLoad out;
      C::eval(g, prm, h, dt, out);
      C::store_history(c, k, h);
      double f;
      if (core_on && core_repulsion(m.core_repulsion_E_star_Pa, p.radius[i], p.radius[j],
                                    std::sqrt(g.dx * g.dx + g.dy * g.dy + g.dz * g.dz), f))
        out.fx += f * g.dx, out.fy += f * g.dy, out.fz += f * g.dz;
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

/// The engine's contacts: Hertz–Mindlin (spec §2).
double contact_forces(const Model& m, State& s, Workspace& w, double dt_hist);

}  // namespace flexdem
