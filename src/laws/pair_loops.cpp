#include "laws/pair_loops.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "core/parallel.hpp"
#include "core/reduce.hpp"
#include "laws/hertz_mindlin.hpp"
#include "laws/parallel_bond.hpp"

namespace flexdem {

namespace {

/// The bond loop over segments of blocks. With `Uniform`, kn, kt and rb come from `u` instead of
/// the per-bond arrays (same values, so the same results bit for bit). With `Fail`, each bond's
/// updated loads are checked against its strength (the law's failure()) and the bonds past it
/// are flagged in w.bond_pending for the failure stage at the end of the step; without, the
/// strength columns are not read at all.
template <bool Uniform, bool Fail>
void bond_blocks(const Model& m, State& s, Workspace& w, double dt, const UniformBondParams& u) {
  const Particles& p = s.particles;
  Bonds& b = s.bonds;
  const std::size_t nb = b.size();
  BondSegments& seg = w.bond_segments;
  const double hertz_on = m.bond_hertz ? 1.0 : 0.0;
  const std::size_t nseg = seg.segments();
  // Restrict-qualified raw pointers let the compiler vectorise the block loop.
  const double* __restrict px = p.x.data();
  const double* __restrict py = p.y.data();
  const double* __restrict pz = p.z.data();
  const double* __restrict pvx = p.vx.data();
  const double* __restrict pvy = p.vy.data();
  const double* __restrict pvz = p.vz.data();
  const double* __restrict pwx = p.wx.data();
  const double* __restrict pwy = p.wy.data();
  const double* __restrict pwz = p.wz.data();
  const double* __restrict pr = p.radius.data();
  const std::uint32_t* __restrict bi = b.i.data();
  const std::uint32_t* __restrict bj = b.j.data();
  const std::uint16_t* __restrict li = seg.li.data();
  const std::uint16_t* __restrict lj = seg.lj.data();
  using L = laws::ParallelBond;
  double* __restrict T = b.col[L::col_tension].data();
  double* __restrict fsx = b.col[L::col_fsx].data();
  double* __restrict fsy = b.col[L::col_fsy].data();
  double* __restrict fsz = b.col[L::col_fsz].data();
  double* __restrict mn = b.col[L::col_mn].data();
  double* __restrict msx = b.col[L::col_msx].data();
  double* __restrict msy = b.col[L::col_msy].data();
  double* __restrict msz = b.col[L::col_msz].data();
  double* __restrict bnx = b.col[L::col_nx].data();
  double* __restrict bny = b.col[L::col_ny].data();
  double* __restrict bnz = b.col[L::col_nz].data();
  const double* __restrict kn = b.col[L::col_kn].data();
  const double* __restrict kt = b.col[L::col_kt].data();
  const double* __restrict rb = b.col[L::col_rb].data();
  const double* __restrict hk = b.col[L::col_hertz_k].data();
  const std::uint8_t* __restrict intact = b.intact.data();
  const double* __restrict sigc = b.col[L::col_sigma_c].data();
  const double* __restrict tauc = b.col[L::col_tau_c].data();
  std::uint8_t* __restrict pending = w.bond_pending.data();
  std::uint8_t* __restrict block_pending = w.block_pending.data();
  const double ukn = u.kn, ukt = u.kt, urb = u.rb;
  constexpr std::size_t R = BondSegments::kStride;

  // Per segment: zero its records; per block of the segment: (1) gather particle data into
  // contiguous block-local arrays, (2) evaluate the law in a branch-free loop over contiguous data,
  // which the compiler vectorises, (3) add the loads into the segment's records in bond order.
  // Segments may go to any thread in any order: the sums depend only on the segmentation.
  parallel::for_each_block(nseg, [&](std::size_t g) {
    double* acc = seg.acc.data() + std::size_t{seg.first_record[g]} * R;
    std::memset(acc, 0, (seg.first_record[g + 1] - seg.first_record[g]) * R * sizeof(double));
    const std::size_t s1 = std::min(nb, (g + 1) * BondSegments::kBonds);
    for (std::size_t k0 = g * BondSegments::kBonds; k0 < s1; k0 += kPairBlock) {
      const std::size_t len = std::min(s1, k0 + kPairBlock) - k0;
      alignas(64) double G[15][kPairBlock];
      alignas(64) double O[11][kPairBlock];
      for (std::size_t q = 0; q < len; ++q) {
        const std::uint32_t i = bi[k0 + q], j = bj[k0 + q];
        G[0][q] = px[j] - px[i], G[1][q] = py[j] - py[i], G[2][q] = pz[j] - pz[i];
        G[3][q] = pr[i], G[4][q] = pr[j];
        G[5][q] = pvx[j] - pvx[i], G[6][q] = pvy[j] - pvy[i], G[7][q] = pvz[j] - pvz[i];
        G[8][q] = pwx[i], G[9][q] = pwy[i], G[10][q] = pwz[i];
        G[11][q] = pwx[j], G[12][q] = pwy[j], G[13][q] = pwz[j];
      }
      // The intact flags as doubles: a byte array in the law loop makes GCC vectorise it 64 bonds
      // at a time (the vector width of bytes), which spills most of its registers.
#pragma omp simd
      for (std::size_t q = 0; q < len; ++q) G[14][q] = static_cast<int>(intact[k0 + q]);
#pragma omp simd
      for (std::size_t q = 0; q < len; ++q) {
        const std::size_t k = k0 + q;
        const laws::ParallelBond::Geometry gm{G[0][q], G[1][q],  G[2][q],  G[3][q],  G[4][q],
                                              G[5][q], G[6][q],  G[7][q],  G[8][q],  G[9][q],
                                              G[10][q], G[11][q], G[12][q], G[13][q]};
        const laws::ParallelBond::Params prm{Uniform ? ukn : kn[k], Uniform ? ukt : kt[k],
                                             Uniform ? urb : rb[k], hk[k] * hertz_on};
        laws::ParallelBond::History h{T[k],  fsx[k], fsy[k], fsz[k], mn[k], msx[k],
                                      msy[k], msz[k], bnx[k], bny[k], bnz[k]};
        laws::ParallelBond::Load out;
        laws::ParallelBond::eval(gm, prm, h, dt, out);
        // A broken bond (intact = 0) carries nothing; its history runs on but means nothing.
        const double on = G[14][q];
        T[k] = h.T, fsx[k] = h.fsx, fsy[k] = h.fsy, fsz[k] = h.fsz, mn[k] = h.mn;
        msx[k] = h.msx, msy[k] = h.msy, msz[k] = h.msz, bnx[k] = h.nx, bny[k] = h.ny, bnz[k] = h.nz;
        O[0][q] = out.fx * on, O[1][q] = out.fy * on, O[2][q] = out.fz * on;
        O[3][q] = out.mix * on, O[4][q] = out.miy * on, O[5][q] = out.miz * on;
        O[6][q] = out.mjx * on, O[7][q] = out.mjy * on, O[8][q] = out.mjz * on;
        if constexpr (Fail) {
          // The law's failure check on the loads just computed (spec §8), as two margins.
          const laws::ParallelBond::Margins mg = laws::ParallelBond::failure_margins(
              laws::ParallelBond::rim_stress(prm, h), {sigc[k], tauc[k]});
          O[9][q] = mg.normal, O[10][q] = mg.shear;
        }
      }
      if constexpr (Fail) {
        // Intact bonds with a margin >= 0 break at the end of the step (step/bond_breaks.hpp).
        int any = 0;
        for (std::size_t q = 0; q < len; ++q)
          any |= (G[14][q] > 0) & ((O[9][q] >= 0) | (O[10][q] >= 0));
        block_pending[k0 / kPairBlock] = static_cast<std::uint8_t>(any);
        if (any)  // rare: the block's modes, for the failure stage
          for (std::size_t q = 0; q < len; ++q)
            pending[k0 + q] = G[14][q] > 0 ? static_cast<std::uint8_t>(
                                                 laws::ParallelBond::failure_mode(O[9][q], O[10][q]))
                                           : std::uint8_t{0};
      }
      // (3) In bond order: i gets -F_j and M_i, j gets F_j and M_j.
      for (std::size_t q = 0; q < len; ++q) {
        double* ai = acc + std::size_t{li[k0 + q]} * R;
        double* aj = acc + std::size_t{lj[k0 + q]} * R;
        ai[0] -= O[0][q], ai[1] -= O[1][q], ai[2] -= O[2][q];
        ai[3] += O[3][q], ai[4] += O[4][q], ai[5] += O[5][q];
        aj[0] += O[0][q], aj[1] += O[1][q], aj[2] += O[2][q];
        aj[3] += O[6][q], aj[4] += O[7][q], aj[5] += O[8][q];
      }
    }
  });
}

}  // namespace

UniformBondParams uniform_bond_params(const Bonds& b) {
  UniformBondParams u;
  if (b.size() == 0) return u;
  using L = laws::ParallelBond;
  const avec<double>&kn = b.col[L::col_kn], &kt = b.col[L::col_kt], &rb = b.col[L::col_rb];
  u.kn = kn[0], u.kt = kt[0], u.rb = rb[0];
  for (std::size_t k = 1; k < b.size(); ++k)
    if (kn[k] != u.kn || kt[k] != u.kt || rb[k] != u.rb) return UniformBondParams{};
  u.on = true;
  return u;
}

void bond_forces(const Model& m, State& s, Workspace& w, double dt) {
  if (w.bond_segments.li.size() != s.bonds.size())
    throw std::logic_error(
        "bond_forces: bond segments are stale (Engine::refresh after changing bonds)");
  if (w.bond_failure && (w.bond_pending.size() != s.bonds.size() ||
                         w.block_pending.size() != (s.bonds.size() + kPairBlock - 1) / kPairBlock))
    throw std::logic_error("bond_forces: failure flags are stale (Engine::refresh)");
  const UniformBondParams& u = w.uniform_bonds;
  if (w.bond_failure)
    u.on ? bond_blocks<true, true>(m, s, w, dt, u) : bond_blocks<false, true>(m, s, w, dt, u);
  else
    u.on ? bond_blocks<true, false>(m, s, w, dt, u) : bond_blocks<false, false>(m, s, w, dt, u);
}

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
