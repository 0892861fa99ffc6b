#include "laws/pair_loops.hpp"

#include <algorithm>

#ifdef __AVX512F__
#include <immintrin.h>
#endif

#include "core/reduce.hpp"
#include "laws/hertz_mindlin.hpp"
#include "laws/parallel_bond.hpp"

namespace flexdem {

namespace {

#ifdef __AVX512F__
/// Permutations that turn the transposed 8 x 8 block B (B[l] = components 0..7 of bond l, of
/// which the first 6 are the slot) into the 6 output vectors of 8 consecutive slots: output
/// vector m holds flat elements e = 8m + j (bond e / 6, component e % 6), drawn from bonds
/// l0 = 8m / 6 and l0 + 1.
struct SlotPermutes {
  alignas(64) long long idx[BondLoads::kStride][8];
  int l0[BondLoads::kStride];
};
constexpr SlotPermutes make_slot_permutes() {
  constexpr int nc = static_cast<int>(BondLoads::kStride);
  SlotPermutes s{};
  for (int m = 0; m < nc; ++m) {
    s.l0[m] = (8 * m) / nc;
    for (int j = 0; j < 8; ++j) {
      const int e = 8 * m + j, l = e / nc, c = e % nc;
      s.idx[m][j] = l == s.l0[m] ? c : 8 + c;
    }
  }
  return s;
}
inline constexpr SlotPermutes kSlotPermutes = make_slot_permutes();

/// Writes the slots of the 8 bonds q..q+7 of a block: out[6 l + c] = O[c][q + l], i.e. the 6 x 8
/// block of loads transposed, with two-source permutes instead of 48 scalar moves (the scalar
/// loop took ~18 % of the bond stage). Pure data movement: the slots are bit for bit the same.
/// (Only permutes: GCC 12 warns falsely about the unpack intrinsics.)
[[gnu::always_inline]] inline void store_slots8(
    const double (&O)[BondLoads::kStride][kPairBlock], std::size_t q, double* out) {
  static_assert(BondLoads::kStride == 6);
  const __m512d r0 = _mm512_load_pd(&O[0][q]), r1 = _mm512_load_pd(&O[1][q]);
  const __m512d r2 = _mm512_load_pd(&O[2][q]), r3 = _mm512_load_pd(&O[3][q]);
  const __m512d r4 = _mm512_load_pd(&O[4][q]), r5 = _mm512_load_pd(&O[5][q]);
  // 8x8 transpose in three rounds of two-source permutes, B[l] = (O[0][q+l], ..., O[5][q+l],
  // two unused); rows 6 and 7 do not exist, any vector stands in for them.
  const __m512i lo = _mm512_setr_epi64(0, 8, 2, 10, 4, 12, 6, 14);
  const __m512i hi = _mm512_setr_epi64(1, 9, 3, 11, 5, 13, 7, 15);
  const __m512d s0 = _mm512_permutex2var_pd(r0, lo, r1), s1 = _mm512_permutex2var_pd(r0, hi, r1);
  const __m512d s2 = _mm512_permutex2var_pd(r2, lo, r3), s3 = _mm512_permutex2var_pd(r2, hi, r3);
  const __m512d s4 = _mm512_permutex2var_pd(r4, lo, r5), s5 = _mm512_permutex2var_pd(r4, hi, r5);
  const __m512i ia = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
  const __m512i ib = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  // uXg: rows of the half X (a: 0..3, b: 4..7) at columns g and g + 4.
  const __m512d ua0 = _mm512_permutex2var_pd(s0, ia, s2), ua2 = _mm512_permutex2var_pd(s0, ib, s2);
  const __m512d ua1 = _mm512_permutex2var_pd(s1, ia, s3), ua3 = _mm512_permutex2var_pd(s1, ib, s3);
  const __m512d ub0 = _mm512_permutex2var_pd(s4, ia, s4), ub2 = _mm512_permutex2var_pd(s4, ib, s4);
  const __m512d ub1 = _mm512_permutex2var_pd(s5, ia, s5), ub3 = _mm512_permutex2var_pd(s5, ib, s5);
  const __m512i ic = _mm512_setr_epi64(0, 1, 2, 3, 8, 9, 10, 11);
  const __m512i id = _mm512_setr_epi64(4, 5, 6, 7, 12, 13, 14, 15);
  const __m512d B[8] = {
      _mm512_permutex2var_pd(ua0, ic, ub0), _mm512_permutex2var_pd(ua1, ic, ub1),
      _mm512_permutex2var_pd(ua2, ic, ub2), _mm512_permutex2var_pd(ua3, ic, ub3),
      _mm512_permutex2var_pd(ua0, id, ub0), _mm512_permutex2var_pd(ua1, id, ub1),
      _mm512_permutex2var_pd(ua2, id, ub2), _mm512_permutex2var_pd(ua3, id, ub3)};
  const SlotPermutes& P = kSlotPermutes;
#pragma GCC unroll 6
  for (std::size_t m = 0; m < BondLoads::kStride; ++m)
    _mm512_storeu_pd(out + 8 * m, _mm512_permutex2var_pd(B[P.l0[m]], _mm512_load_si512(P.idx[m]),
                                                         B[P.l0[m] + 1]));
}
#endif

/// The bond loop over blocks. With `Uniform`, kn, kt and rb come from `u` instead of the per-bond
/// arrays (same values, so the same results bit for bit).
template <bool Uniform>
void bond_blocks(const Model& m, State& s, Workspace& w, double dt, const UniformBondParams& u) {
  const Particles& p = s.particles;
  Bonds& b = s.bonds;
  const std::size_t nb = b.size();
  BondLoads& L = w.bond_loads;
  const double hertz_on = m.bond_hertz ? 1.0 : 0.0;
  const std::size_t nblocks = (nb + kPairBlock - 1) / kPairBlock;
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
  double* __restrict T = b.tension.data();
  double* __restrict fsx = b.fsx.data();
  double* __restrict fsy = b.fsy.data();
  double* __restrict fsz = b.fsz.data();
  double* __restrict mn = b.mn.data();
  double* __restrict msx = b.msx.data();
  double* __restrict msy = b.msy.data();
  double* __restrict msz = b.msz.data();
  double* __restrict bnx = b.nx.data();
  double* __restrict bny = b.ny.data();
  double* __restrict bnz = b.nz.data();
  const double* __restrict kn = b.kn.data();
  const double* __restrict kt = b.kt.data();
  const double* __restrict rb = b.rb.data();
  const double* __restrict hk = b.hertz_k.data();
  const std::uint8_t* __restrict intact = b.intact.data();
  double* __restrict out_slots = L.v.data();
  const double ukn = u.kn, ukt = u.kt, urb = u.rb;

  // Per block: (1) gather particle data into contiguous block-local arrays, (2) evaluate the law
  // in a branch-free loop over contiguous data, which the compiler vectorises, (3) scatter the
  // loads into the per-pair-end slots.
#pragma omp parallel for schedule(static)
  for (std::size_t blk = 0; blk < nblocks; ++blk) {
    const std::size_t k0 = blk * kPairBlock, k1 = std::min(nb, k0 + kPairBlock);
    const std::size_t len = k1 - k0;
    alignas(64) double G[14][kPairBlock];
    alignas(64) double O[BondLoads::kStride][kPairBlock];
    for (std::size_t q = 0; q < len; ++q) {
      const std::uint32_t i = bi[k0 + q], j = bj[k0 + q];
      G[0][q] = px[j] - px[i], G[1][q] = py[j] - py[i], G[2][q] = pz[j] - pz[i];
      G[3][q] = pr[i], G[4][q] = pr[j];
      G[5][q] = pvx[j] - pvx[i], G[6][q] = pvy[j] - pvy[i], G[7][q] = pvz[j] - pvz[i];
      G[8][q] = pwx[i], G[9][q] = pwy[i], G[10][q] = pwz[i];
      G[11][q] = pwx[j], G[12][q] = pwy[j], G[13][q] = pwz[j];
    }
#pragma omp simd
    for (std::size_t q = 0; q < len; ++q) {
      const std::size_t k = k0 + q;
      const laws::ParallelBond::Geometry g{G[0][q], G[1][q],  G[2][q],  G[3][q],  G[4][q],
                                           G[5][q], G[6][q],  G[7][q],  G[8][q],  G[9][q],
                                           G[10][q], G[11][q], G[12][q], G[13][q]};
      const laws::ParallelBond::Params prm{Uniform ? ukn : kn[k], Uniform ? ukt : kt[k],
                                           Uniform ? urb : rb[k], hk[k] * hertz_on};
      laws::ParallelBond::History h{T[k],  fsx[k], fsy[k], fsz[k], mn[k], msx[k],
                                    msy[k], msz[k], bnx[k], bny[k], bnz[k]};
      laws::ParallelBond::Load out;
      laws::ParallelBond::eval(g, prm, h, dt, out);
      // Room for failure: a broken bond (intact = 0) carries nothing.
      const double on = static_cast<double>(intact[k]);
      T[k] = h.T, fsx[k] = h.fsx, fsy[k] = h.fsy, fsz[k] = h.fsz, mn[k] = h.mn;
      msx[k] = h.msx, msy[k] = h.msy, msz[k] = h.msz, bnx[k] = h.nx, bny[k] = h.ny, bnz[k] = h.nz;
      // The slot holds F_j and M_j; the gather gets M_i from moment balance (BondLoads).
      O[0][q] = out.fx * on, O[1][q] = out.fy * on, O[2][q] = out.fz * on;
      O[3][q] = out.mjx * on, O[4][q] = out.mjy * on, O[5][q] = out.mjz * on;
    }
    std::size_t q = 0;
#ifdef __AVX512F__
    for (; q + 8 <= len; q += 8)
      store_slots8(O, q, out_slots + (k0 + q) * BondLoads::kStride);
#endif
    for (; q < len; ++q) {
      double* sl = out_slots + (k0 + q) * BondLoads::kStride;
      for (std::size_t c = 0; c < BondLoads::kStride; ++c) sl[c] = O[c][q];
    }
  }
}

}  // namespace

UniformBondParams uniform_bond_params(const Bonds& b) {
  UniformBondParams u;
  if (b.size() == 0) return u;
  u.kn = b.kn[0], u.kt = b.kt[0], u.rb = b.rb[0];
  for (std::size_t k = 1; k < b.size(); ++k)
    if (b.kn[k] != u.kn || b.kt[k] != u.kt || b.rb[k] != u.rb) return UniformBondParams{};
  u.on = true;
  return u;
}

void bond_forces(const Model& m, State& s, Workspace& w, double dt) {
  w.bond_loads.resize(s.bonds.size());
  if (w.uniform_bonds.on)
    bond_blocks<true>(m, s, w, dt, w.uniform_bonds);
  else
    bond_blocks<false>(m, s, w, dt, w.uniform_bonds);
}

double contact_forces(const Model& m, State& s, Workspace& w, double dt) {
  const Particles& p = s.particles;
  Contacts& c = s.contacts;
  const std::size_t nc = c.size();
  w.contact_loads.resize(nc);
  w.contact_dissipated.resize(nc);
  PairLoads& L = w.contact_loads;
  const avec<double>& r = s.use_contact_radius ? p.contact_radius : p.radius;
  const bool core_on = s.use_contact_radius && m.core_repulsion_E_star_Pa > 0;
  const std::size_t nblocks = (nc + kPairBlock - 1) / kPairBlock;
#pragma omp parallel for schedule(static)
  for (std::size_t blk = 0; blk < nblocks; ++blk) {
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
          const double f = 4.0 / 3.0 * m.core_repulsion_E_star_Pa * std::sqrt(Rs) * ov *
                           std::sqrt(ov) / dist;
          out.fx += f * dx, out.fy += f * dy, out.fz += f * dz;
        }
      }
      double* sl = L.slot(k);
      sl[0] = out.mix, sl[1] = out.miy, sl[2] = out.miz;
      sl[3] = out.fx, sl[4] = out.fy, sl[5] = out.fz;
      sl[6] = out.mjx, sl[7] = out.mjy, sl[8] = out.mjz;
      w.contact_dissipated[k] = out.dissipated;
    }
  }
  const auto d = deterministic_sum<1>(nc, [&](std::size_t k, std::array<double, 1>& acc) {
    acc[0] += w.contact_dissipated[k];
  });
  return d[0];
}

}  // namespace flexdem
