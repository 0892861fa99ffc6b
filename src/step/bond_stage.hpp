#pragma once
// The bond stage (spec §3, §8): one generic loop that drives any bond law over its table
// (HOOMD-blue's evaluator pattern: the law is a small struct, laws/bond_pair.hpp says what it
// provides; the loop gathers its inputs, and adds its loads into per-segment sums,
// step/bond_segments.hpp). Work is cut into fixed blocks (kPairBlock) independent of the thread
// count.
//
// Per segment: zero its records; per block of the segment: (1) gather particle data into
// contiguous block-local arrays, (2) evaluate the law in a branch-free loop over contiguous data,
// which the compiler vectorises, (3) add the loads into the segment's records in bond order.
// Segments may go to any thread in any order: the sums depend only on the segmentation. With
// `fail`, the law's failure margins are checked too and the bonds past their strength flagged
// in `pending` / `block_pending` for the failure stage at the end of the step
// (step/bond_breaks.hpp); without, the law reads no strength at all.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <stdexcept>

#include "core/blocks.hpp"
#include "core/bond_table.hpp"
#include "core/parallel.hpp"
#include "core/particles.hpp"
#include "laws/bond_pair.hpp"
#include "step/bond_segments.hpp"

namespace flexdem {

/// Failure flags of one table, written by the stage (sizes as the table's; empty without
/// failure).
struct BondFailureFlags {
  avec<std::uint8_t>* pending = nullptr;          // [n_bonds] Failure mode, valid in flagged blocks
  std::vector<std::uint8_t>* block_pending = nullptr;  // [n_blocks of kPairBlock]
};

namespace detail {

template <class L, bool Fail, class Variant>
void bond_blocks(const Particles& p, BondTable<L>& b, BondSegments& seg,
                 const typename L::Context& x, Variant variant, double dt,
                 const BondFailureFlags& flags) {
  const std::size_t nb = b.size();
  const std::size_t nseg = seg.segments();
  // Restrict-qualified raw pointers let the compiler vectorise the gather.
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
  const std::uint8_t* __restrict intact = b.intact.data();
  std::uint8_t* pending = Fail ? flags.pending->data() : nullptr;
  std::uint8_t* block_pending = Fail ? flags.block_pending->data() : nullptr;
  std::array<double*, L::n_columns> cols;
  for (std::size_t c = 0; c < L::n_columns; ++c) cols[c] = b.col[c].data();
  constexpr std::size_t R = BondSegments::kStride;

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
        const laws::BondGeometry gm{G[0][q], G[1][q],  G[2][q],  G[3][q],  G[4][q],
                                    G[5][q], G[6][q],  G[7][q],  G[8][q],  G[9][q],
                                    G[10][q], G[11][q], G[12][q], G[13][q]};
        laws::BondLoad out;
        double mn = 0, ms = 0;
        L::template eval_row<Fail>(cols, k0 + q, gm, x, variant, dt, out, mn, ms);
        // A broken bond (intact = 0) carries nothing; its history runs on but means nothing.
        const double on = G[14][q];
        O[0][q] = out.fx * on, O[1][q] = out.fy * on, O[2][q] = out.fz * on;
        O[3][q] = out.mix * on, O[4][q] = out.miy * on, O[5][q] = out.miz * on;
        O[6][q] = out.mjx * on, O[7][q] = out.mjy * on, O[8][q] = out.mjz * on;
        if constexpr (Fail) O[9][q] = mn, O[10][q] = ms;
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
                                                 L::failure_mode(O[9][q], O[10][q]))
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

}  // namespace detail

/// Evaluates every bond of `b` (law L) by one step of length dt (0: loads without advancing
/// history) into the records of `seg` (built from this table); with `fail` the failure check
/// runs too (flags sized for this table). `x` is the law's context (L::context).
template <class L>
void bond_stage(const Particles& p, BondTable<L>& b, BondSegments& seg,
                const typename L::Context& x, double dt, bool fail,
                const BondFailureFlags& flags = {}) {
  if (seg.li.size() != b.size())
    throw std::logic_error("bond_stage: bond segments are stale (Engine::refresh after changing "
                           "bonds)");
  if (fail && (!flags.pending || !flags.block_pending || flags.pending->size() != b.size() ||
               flags.block_pending->size() != (b.size() + kPairBlock - 1) / kPairBlock))
    throw std::logic_error("bond_stage: failure flags are stale (Engine::refresh)");
  L::with_variant(x, [&](auto variant) {
    if constexpr (L::can_fail) {
      if (fail) return detail::bond_blocks<L, true>(p, b, seg, x, variant, dt, flags);
    }
    detail::bond_blocks<L, false>(p, b, seg, x, variant, dt, flags);
  });
}

}  // namespace flexdem
