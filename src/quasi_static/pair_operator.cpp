#include "quasi_static/pair_operator.hpp"

#include <algorithm>
#include <cstdlib>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "core/parallel.hpp"
#include "quasi_static/petsc_call.hpp"
#include "quasi_static/petsc_env.hpp"

namespace flexdem::quasi_static {

namespace {
// The product prefetches the pair kPrefetch ahead and its second end's rows where x and y
// (48 bytes a row each) outgrow the caches, from kPrefetchRows rows on (bench/README.md has the
// measurements on either side of it).
constexpr std::size_t kPrefetch = 16;
constexpr std::size_t kPrefetchRows = 400000;
}  // namespace

const double* DiagonalBlocks::block(std::size_t r) const {
  const auto it = std::lower_bound(rows.begin(), rows.end(), r);
  return it != rows.end() && *it == r ? &blocks[36 * static_cast<std::size_t>(it - rows.begin())] : nullptr;
}
double* DiagonalBlocks::block(std::size_t r) { return const_cast<double*>(std::as_const(*this).block(r)); }

DiagonalBlocks diagonal_blocks(const Evaluation& ev, const std::vector<double>& ground,
                               const Layout& l, const double (&scale)[6]) {
  const std::size_t nrow = l.rows();
  DiagonalBlocks diag;
  for (const SelfBlock& sb : ev.selves)
    if (l.owned[sb.i]) diag.rows.push_back(l.global[sb.i] - l.row_begin);
  std::sort(diag.rows.begin(), diag.rows.end());
  diag.rows.erase(std::unique(diag.rows.begin(), diag.rows.end()), diag.rows.end());
  diag.blocks.assign(36 * diag.rows.size(), 0.0);
  for (const SelfBlock& sb : ev.selves) {
    if (!l.owned[sb.i]) continue;
    double* b = diag.block(l.global[sb.i] - l.row_begin);
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) b[6 * r + c] += scale[r] * sb.K[r][c] * scale[c];
  }
  diag.ground.resize(6 * nrow);
  for (std::size_t r = 0; r < nrow; ++r) {
    const std::uint32_t a = l.local[r];
    for (int c = 0; c < 6; ++c)
      diag.ground[6 * r + c] = scale[c] * ground[6 * std::size_t{a} + c] * scale[c];
  }
  for (std::size_t q = 0; q < diag.rows.size(); ++q)
    for (int c = 0; c < 6; ++c) diag.blocks[36 * q + 7 * c] += diag.ground[6 * diag.rows[q] + c];
  return diag;
}

PairSlots::~PairSlots() {
  if (toghost) VecScatterDestroy(&toghost);
  if (xg) VecDestroy(&xg);
}

std::shared_ptr<const PairSlots> make_slots(const std::vector<PairTangent>& pairs,
                                            const Layout& layout, Vec x) {
  auto out = std::make_shared<PairSlots>();
  std::vector<std::uint32_t>& pair_slots = out->slot;
  const std::uint32_t rb = layout.row_begin, re = layout.row_end;
  constexpr std::uint32_t none = ~std::uint32_t{0};
  std::vector<std::uint32_t> ghost_of(layout.total_rows(), none);  // by global row
  std::vector<PetscInt> rows;  // owned block rows, then the ghosts in order of first use
  for (std::uint32_t r = rb; r < re; ++r) rows.push_back(static_cast<PetscInt>(r));
  pair_slots.resize(2 * pairs.size());
  for (std::size_t k = 0; k < pairs.size(); ++k)
    for (int end = 0; end < 2; ++end) {
      const std::uint32_t g = layout.global[end == 0 ? pairs[k].i : pairs[k].j];
      std::uint32_t slot = g - rb;
      if (g < rb || g >= re) {
        if (ghost_of[g] == none) {
          ghost_of[g] = static_cast<std::uint32_t>(rows.size());
          rows.push_back(static_cast<PetscInt>(g));
        }
        slot = ghost_of[g];
      }
      pair_slots[2 * k + end] = slot;
    }
  // A ghost's slot is >= the rank's rows: not one of its blocks' rows.
  const std::size_t nrow = re - rb;
  out->blocks = RowBlocks::make(nrow, [&](auto&& emit) {
    for (std::size_t k = 0; k < pairs.size(); ++k)
      emit(static_cast<std::uint32_t>(k), pair_slots[2 * k], pair_slots[2 * k + 1]);
  });
  if (std::getenv("FLEXDEM_NEWTON_DEBUG")) {
    const std::size_t np = pairs.size();
    fmt::print(stderr, "linear solver: product in {} blocks of {} rows, {:.1f} % of the pairs in two\n",
               out->blocks.blocks(), out->blocks.rows_per_block,
               np ? 100.0 * static_cast<double>(out->blocks.items.size() - np) / static_cast<double>(np) : 0.0);
  }
  if (mpi_size() == 1) return out;
  IS is;
  FLEXDEM_PETSC(VecCreateSeq(PETSC_COMM_SELF, 6 * static_cast<PetscInt>(rows.size()), &out->xg));
  FLEXDEM_PETSC(ISCreateBlock(PETSC_COMM_SELF, 6, static_cast<PetscInt>(rows.size()),
                              rows.data(), PETSC_COPY_VALUES, &is));
  FLEXDEM_PETSC(VecScatterCreate(x, is, out->xg, nullptr, &out->toghost));
  FLEXDEM_PETSC(ISDestroy(&is));
  return out;
}

void PairOperator::multiply(Vec xv, Vec yv) const {
  if (!ready())
    throw std::logic_error("PairOperator: no tangent since its release: assemble first");
  const std::vector<PairTangent>& prs = *pairs;
  const DiagonalBlocks& dg = *diag;
  const PairSlots& sl = *slots;
  const std::vector<std::uint32_t>& pair_slots = sl.slot;
  const std::vector<std::uint32_t>& block_start = sl.blocks.start;
  const std::vector<std::uint32_t>& block_pairs = sl.blocks.items;
  Vec xg = sl.xg;
  if (2 * prs.size() != pair_slots.size())
    throw std::logic_error("PairOperator: the pair points are not of the slots' pattern");
  FLEXDEM_PETSC(PetscLogEventBegin(pair_product_event(), 0, 0, 0, 0));
  const bool many = mpi_size() > 1;
  const PetscScalar* xl;  // x_l: the owned rows, then the ghosts
  if (many) {
    FLEXDEM_PETSC(VecScatterBegin(sl.toghost, xv, xg, INSERT_VALUES, SCATTER_FORWARD));
    FLEXDEM_PETSC(VecScatterEnd(sl.toghost, xv, xg, INSERT_VALUES, SCATTER_FORWARD));
    FLEXDEM_PETSC(VecGetArrayRead(xg, &xl));
  } else {
    FLEXDEM_PETSC(VecGetArrayRead(xv, &xl));
  }
  PetscScalar* y;
  FLEXDEM_PETSC(VecGetArray(yv, &y));
  const std::size_t nrow = layout->rows();
  const double sr = rotation_scale;  // theta = sr * (the unknown), moment rows times sr
  const std::size_t nb = sl.blocks.blocks();
  const bool prefetch = nrow >= kPrefetchRows;
  parallel::for_each_block(nb, [&](std::size_t blk) {
    const std::size_t r0 = sl.blocks.first_row(blk), r1 = sl.blocks.end_row(blk, nrow);
    for (std::size_t r = r0; r < r1; ++r) {
      const std::size_t e = 6 * r;
      for (int a = 0; a < 6; ++a) y[e + a] = dg.ground[e + a] * xl[e + a];
    }
    // The support blocks whole (the ground on their diagonal): the same sum as a dense row.
    for (auto it = std::lower_bound(dg.rows.begin(), dg.rows.end(), r0);
         it != dg.rows.end() && *it < r1; ++it) {
      const double* D = &dg.blocks[36 * static_cast<std::size_t>(it - dg.rows.begin())];
      const PetscScalar* xr = xl + 6 * std::size_t{*it};
      for (int a = 0; a < 6; ++a) {
        double v = 0;
        for (int c = 0; c < 6; ++c) v += D[6 * a + c] * xr[c];
        y[6 * std::size_t{*it} + a] = v;
      }
    }
    const std::size_t q_end = block_start[blk + 1];
    for (std::size_t q = block_start[blk]; q < q_end; ++q) {
      // The pair kPrefetch ahead and its second end's rows asked for now: on large beams that
      // end lies hundreds of rows from the first, beyond the caches.
      if (prefetch && q + kPrefetch < q_end) {
        const std::size_t kp = block_pairs[q + kPrefetch];
        __builtin_prefetch(&prs[kp].point);
        const std::size_t sp = std::size_t{pair_slots[2 * kp + 1]};
        __builtin_prefetch(xl + 6 * sp);
        __builtin_prefetch(y + 6 * sp, 1);
      }
      const std::size_t k = block_pairs[q];
      const std::uint32_t si = pair_slots[2 * k], sj = pair_slots[2 * k + 1];
      const bool own_i = si >= r0 && si < r1, own_j = sj >= r0 && sj < r1;
      const PetscScalar* qi = xl + 6 * std::size_t{si};
      const PetscScalar* qj = xl + 6 * std::size_t{sj};
      const laws::PairPoint& t = prs[k].point;
      const double* n = t.n;
      // With theta = sr q_rot: du = u_j - u_i + l_i n x theta_i + l_j n x theta_j
      // = u_j - u_i + n x s, s = li q_rot,i + lj q_rot,j (li = sr l_i); dtheta = theta_j - theta_i.
      // (The cross product taken once for both arms.)
      const double li = sr * t.li, lj = sr * t.lj;
      double s[3], du[3], dt[3];
      for (int a = 0; a < 3; ++a) {
        s[a] = li * qi[3 + a] + lj * qj[3 + a];
        dt[a] = sr * (qj[3 + a] - qi[3 + a]);
      }
      for (int a = 0; a < 3; ++a) {
        const int a1 = (a + 1) % 3, a2 = (a + 2) % 3;
        du[a] = (qj[a] - qi[a]) + (n[a1] * s[a2] - n[a2] * s[a1]);
      }
      // K_u du = k_s du + (k_n - k_s)(n . du) n, K_theta dtheta alike with k_b and k_t.
      const double cu = (t.k.normal - t.k.shear) * (n[0] * du[0] + n[1] * du[1] + n[2] * du[2]);
      const double ct = (t.k.twist - t.k.bend) * (n[0] * dt[0] + n[1] * dt[1] + n[2] * dt[2]);
      double Fu[3], M[3], Fxn[3];  // K_u du, sr K_theta dtheta, Fu x n
      for (int a = 0; a < 3; ++a) {
        Fu[a] = t.k.shear * du[a] + cu * n[a];
        M[a] = sr * (t.k.bend * dt[a] + ct * n[a]);
      }
      for (int a = 0; a < 3; ++a) {
        const int a1 = (a + 1) % 3, a2 = (a + 2) % 3;
        Fxn[a] = Fu[a1] * n[a2] - Fu[a2] * n[a1];
      }
      // K q = B^T F + C^T M: (-F, l_i F x n - M) on i, (F, l_j F x n + M) on j (moment rows
      // times sr).
      if (own_i) {
        PetscScalar* yi = y + 6 * std::size_t{si};
        for (int a = 0; a < 3; ++a) {
          yi[a] -= Fu[a];
          yi[3 + a] += li * Fxn[a] - M[a];
        }
      }
      if (own_j) {
        PetscScalar* yj = y + 6 * std::size_t{sj};
        for (int a = 0; a < 3; ++a) {
          yj[a] += Fu[a];
          yj[3 + a] += lj * Fxn[a] + M[a];
        }
      }
    }
  });
  FLEXDEM_PETSC(VecRestoreArray(yv, &y));
  FLEXDEM_PETSC(VecRestoreArrayRead(many ? xg : xv, &xl));
  FLEXDEM_PETSC(PetscLogEventEnd(pair_product_event(), 0, 0, 0, 0));
}

}  // namespace flexdem::quasi_static
