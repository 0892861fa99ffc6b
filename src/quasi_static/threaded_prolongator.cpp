#include "quasi_static/threaded_prolongator.hpp"

#include <algorithm>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

#include "core/parallel.hpp"
#include "quasi_static/seqaij_access.hpp"

namespace flexdem::quasi_static {

namespace {

// The restriction's blocks of fine rows: this many at most, and no fewer than kMinBlockRows rows
// each, whatever the thread count (the bits depend on the blocks). Sixteen coarse vectors cost
// 16 x 8 bytes per coarse unknown, about 3 % of the prolongator's own storage.
constexpr std::size_t kBlocks = 16;
constexpr std::size_t kMinBlockRows = 1024;
// The interpolation's blocks of rows (any blocking gives the same bits: a row is one sum).
constexpr std::size_t kRowsPerTask = 4096;

struct Prolongator {
  Mat aij = nullptr;  // referenced
  PetscInt nrow = 0, ncol = 0;
  std::size_t blocks = 1, rows_per_block = 0;
  std::vector<PetscInt> col_lo, col_hi;  // [blocks] the coarse columns block b's rows reach
  std::vector<std::size_t> part_at;      // [blocks + 1] block b's coarse vector in `part`
  std::vector<PetscScalar> part;         // the blocks' coarse vectors, each over [lo, hi)
};

using detail::Arrays;
using detail::Rows;

Prolongator* context(Mat S) {
  void* ctx = nullptr;
  MatShellGetContext(S, &ctx);
  return static_cast<Prolongator*>(ctx);
}

PetscErrorCode destroy(void* ctx) {
  auto* p = static_cast<Prolongator*>(ctx);
  PetscCall(MatDestroy(&p->aij));
  delete p;
  return 0;
}

// y = (w ? w : 0) + P x; w may be y.
PetscErrorCode interpolate(Mat S, Vec x, Vec w, Vec y) {
  const Prolongator& p = *context(S);
  const Rows r(p.aij);
  const Arrays v(x, w, y);
  const std::size_t n = static_cast<std::size_t>(p.nrow);
  parallel::for_each_block((n + kRowsPerTask - 1) / kRowsPerTask, [&](std::size_t blk) {
    const std::size_t r0 = blk * kRowsPerTask, r1 = std::min(n, r0 + kRowsPerTask);
    for (std::size_t i = r0; i < r1; ++i) {
      double s = v.base ? v.base[i] : 0.0;
      for (PetscInt k = r.ia[i]; k < r.ia[i + 1]; ++k) s += r.va[k] * v.xa[r.ja[k]];
      v.ya[i] = s;
    }
  });
  return 0;
}

// y = (w ? w : 0) + P^T x; w may be y.
PetscErrorCode restrict_(Mat S, Vec x, Vec w, Vec y) {
  Prolongator& p = *context(S);
  const Rows r(p.aij);
  const Arrays v(x, w, y);
  const std::size_t n = static_cast<std::size_t>(p.nrow);
  // Each block of fine rows into its own coarse vector, in row order.
  parallel::for_each_block(p.blocks, [&](std::size_t b) {
    const PetscInt lo = p.col_lo[b], hi = p.col_hi[b];
    if (hi <= lo) return;
    PetscScalar* part = p.part.data() + p.part_at[b] - static_cast<std::size_t>(lo);
    std::fill(part + lo, part + hi, 0.0);
    const std::size_t r0 = b * p.rows_per_block, r1 = std::min(n, r0 + p.rows_per_block);
    for (std::size_t i = r0; i < r1; ++i) {
      const double xi = v.xa[i];
      for (PetscInt k = r.ia[i]; k < r.ia[i + 1]; ++k) part[r.ja[k]] += r.va[k] * xi;
    }
  });
  // Then each coarse entry as the sum of the blocks that reach it, in block order.
  const std::size_t m = static_cast<std::size_t>(p.ncol);
  parallel::for_each_block((m + kRowsPerTask - 1) / kRowsPerTask, [&](std::size_t blk) {
    const std::size_t c0 = blk * kRowsPerTask, c1 = std::min(m, c0 + kRowsPerTask);
    for (std::size_t c = c0; c < c1; ++c) {
      const auto cc = static_cast<PetscInt>(c);
      double s = 0.0;
      for (std::size_t b = 0; b < p.blocks; ++b)
        if (cc >= p.col_lo[b] && cc < p.col_hi[b])
          s += p.part[p.part_at[b] + static_cast<std::size_t>(cc - p.col_lo[b])];
      v.ya[c] = v.base ? v.base[c] + s : s;
    }
  });
  return 0;
}

PetscErrorCode mult(Mat S, Vec x, Vec y) { return interpolate(S, x, nullptr, y); }
PetscErrorCode mult_add(Mat S, Vec x, Vec w, Vec y) { return interpolate(S, x, w, y); }
PetscErrorCode mult_transpose(Mat S, Vec x, Vec y) { return restrict_(S, x, nullptr, y); }
PetscErrorCode mult_transpose_add(Mat S, Vec x, Vec w, Vec y) { return restrict_(S, x, w, y); }

void must(PetscErrorCode rc, const char* what) {
  if (rc != 0)
    throw std::logic_error(fmt::format("threaded prolongator: {} failed with error code {}", what, rc));
}

}  // namespace

Mat make_threaded_prolongator(Mat aij) {
  PetscBool seq = PETSC_FALSE;
  must(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(aij), MATSEQAIJ, &seq), "type");
  if (!seq) throw std::logic_error("threaded prolongator: not a SeqAIJ matrix");
  auto* p = new Prolongator;
  p->aij = aij;
  must(PetscObjectReference(reinterpret_cast<PetscObject>(aij)), "PetscObjectReference");
  must(MatGetSize(aij, &p->nrow, &p->ncol), "MatGetSize");
  const std::size_t n = static_cast<std::size_t>(p->nrow);
  p->blocks = std::clamp<std::size_t>(n / kMinBlockRows, 1, kBlocks);
  p->rows_per_block = (n + p->blocks - 1) / p->blocks;
  p->col_lo.assign(p->blocks, p->ncol);
  p->col_hi.assign(p->blocks, 0);
  {
    const Rows r(aij);
    for (std::size_t b = 0; b < p->blocks; ++b) {
      const std::size_t r0 = b * p->rows_per_block, r1 = std::min(n, r0 + p->rows_per_block);
      for (std::size_t i = r0; i < r1; ++i)
        for (PetscInt k = r.ia[i]; k < r.ia[i + 1]; ++k) {
          p->col_lo[b] = std::min(p->col_lo[b], r.ja[k]);
          p->col_hi[b] = std::max(p->col_hi[b], r.ja[k] + 1);
        }
    }
  }
  p->part_at.assign(p->blocks + 1, 0);
  for (std::size_t b = 0; b < p->blocks; ++b)
    p->part_at[b + 1] =
        p->part_at[b] + static_cast<std::size_t>(std::max<PetscInt>(p->col_hi[b] - p->col_lo[b], 0));
  p->part.assign(p->part_at.back(), 0.0);

  PetscInt mloc, nloc;
  must(MatGetLocalSize(aij, &mloc, &nloc), "MatGetLocalSize");
  Mat S = nullptr;
  must(MatCreateShell(PetscObjectComm(reinterpret_cast<PetscObject>(aij)), mloc, nloc, p->nrow,
                      p->ncol, p, &S),
       "MatCreateShell");
  must(MatShellSetContextDestroy(S, destroy), "MatShellSetContextDestroy");
  must(MatShellSetOperation(S, MATOP_MULT, reinterpret_cast<void (*)(void)>(mult)), "MATOP_MULT");
  must(MatShellSetOperation(S, MATOP_MULT_ADD, reinterpret_cast<void (*)(void)>(mult_add)),
       "MATOP_MULT_ADD");
  must(MatShellSetOperation(S, MATOP_MULT_TRANSPOSE, reinterpret_cast<void (*)(void)>(mult_transpose)),
       "MATOP_MULT_TRANSPOSE");
  must(MatShellSetOperation(S, MATOP_MULT_TRANSPOSE_ADD,
                            reinterpret_cast<void (*)(void)>(mult_transpose_add)),
       "MATOP_MULT_TRANSPOSE_ADD");
  return S;
}

namespace {
/// f(level, its interpolation, whether it is of `type`) for every level of `mg` below the coarsest.
template <class F>
void each_interpolation(PC mg, MatType type, F&& f) {
  PetscInt levels = 0;
  must(PCMGGetLevels(mg, &levels), "PCMGGetLevels");
  for (PetscInt l = 1; l < levels; ++l) {
    Mat I = nullptr;
    must(PCMGGetInterpolation(mg, l, &I), "PCMGGetInterpolation");
    PetscBool is = PETSC_FALSE;
    must(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(I), type, &is), "type");
    f(l, I, is == PETSC_TRUE);
  }
}
}  // namespace

int thread_prolongators(PC mg, std::size_t min_rows) {
  int wrapped = 0;
  each_interpolation(mg, MATSEQAIJ, [&](PetscInt l, Mat I, bool seq) {
    PetscInt rows = 0, cols = 0;
    must(MatGetSize(I, &rows, &cols), "MatGetSize");
    if (!seq || static_cast<std::size_t>(rows) < min_rows) return;
    Mat R = nullptr;
    must(PCMGGetRestriction(mg, l, &R), "PCMGGetRestriction");
    if (R != I) return;  // a restriction of its own: not GAMG's
    Mat S = make_threaded_prolongator(I);
    // The level's restriction is the same matrix (PCMG applies its transpose): both replaced, so
    // that the level holds the AIJ only through the shell.
    must(PCMGSetInterpolation(mg, l, S), "PCMGSetInterpolation");
    must(PCMGSetRestriction(mg, l, S), "PCMGSetRestriction");
    must(MatDestroy(&S), "MatDestroy");
    ++wrapped;
  });
  return wrapped;
}

int unthread_prolongators(PC mg) {
  int restored = 0;
  each_interpolation(mg, MATSHELL, [&](PetscInt l, Mat S, bool shell) {
    if (!shell) return;
    void (*op)(void) = nullptr;
    must(MatShellGetOperation(S, MATOP_MULT, &op), "MatShellGetOperation");
    if (op != reinterpret_cast<void (*)(void)>(mult)) return;  // not one of ours
    Mat aij = context(S)->aij;
    // The level takes its AIJ back (its own reference first: the shell, and with it the
    // shell's reference, goes when the level lets go of it).
    must(PetscObjectReference(reinterpret_cast<PetscObject>(aij)), "PetscObjectReference");
    must(PCMGSetInterpolation(mg, l, aij), "PCMGSetInterpolation");
    must(PCMGSetRestriction(mg, l, aij), "PCMGSetRestriction");
    must(MatDestroy(&aij), "MatDestroy");
    ++restored;
  });
  return restored;
}

}  // namespace flexdem::quasi_static
