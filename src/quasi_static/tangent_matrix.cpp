#include "quasi_static/tangent_matrix.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <stdexcept>

#include <fmt/format.h>

#include "core/parallel.hpp"
#include "core/stopwatch.hpp"
#include "quasi_static/petsc_call.hpp"

namespace flexdem::quasi_static {

void create_blocked(Mat& M, MatType type, const std::vector<PairTangent>& pairs, const Layout& l) {
  const std::size_t nrow = l.rows();
  std::vector<std::vector<std::uint32_t>> rowcols(nrow);  // full block rows
  auto add = [&](std::uint32_t gr, std::uint32_t gc) {
    if (l.owns_row(gr)) rowcols[gr - l.row_begin].push_back(gc);
  };
  for (std::size_t r = 0; r < nrow; ++r) rowcols[r].push_back(l.row_begin + static_cast<std::uint32_t>(r));
  for (const PairTangent& p : pairs) {
    const std::uint32_t gi = l.global[p.i], gj = l.global[p.j];
    add(gi, gj), add(gj, gi);
  }
  // Block counts per row in the diagonal and off-diagonal parts, of the full rows and of
  // their upper triangles.
  std::vector<PetscInt> dnnz(nrow), onnz(nrow), dup(nrow), oup(nrow);
  for (std::size_t r = 0; r < nrow; ++r) {
    auto& c = rowcols[r];
    std::sort(c.begin(), c.end());
    c.erase(std::unique(c.begin(), c.end()), c.end());
    const std::uint32_t gr = l.row_begin + static_cast<std::uint32_t>(r);
    for (std::uint32_t g : c) {
      const bool in = l.owns_row(g);
      (in ? dnnz[r] : onnz[r]) += 1;
      if (g >= gr) (in ? dup[r] : oup[r]) += 1;
    }
    std::vector<std::uint32_t>().swap(c);
  }
  const PetscInt nloc = 6 * static_cast<PetscInt>(nrow);
  FLEXDEM_PETSC(MatCreate(PETSC_COMM_WORLD, &M));
  FLEXDEM_PETSC(MatSetSizes(M, nloc, nloc, PETSC_DETERMINE, PETSC_DETERMINE));
  FLEXDEM_PETSC(MatSetBlockSize(M, 6));
  FLEXDEM_PETSC(MatSetType(M, type));
  FLEXDEM_PETSC(MatXAIJSetPreallocation(M, 6, dnnz.data(), onnz.data(), dup.data(), oup.data()));
  FLEXDEM_PETSC(MatSetOption(M, MAT_SYMMETRIC, PETSC_TRUE));
}

namespace {

// The AIJ matrix's block rows, grouped for one insertion per row. For this rank's row r: its
// block columns cols[row[r] .. row[r + 1]), sorted, the diagonal included; for the k-th of
// them, the pair blocks that add into it, ref[ref_start[k] .. ref_start[k + 1]), in pair order,
// each as pair << 2 | side << 1 | other (the block K[6 side.., 6 other..] of the pair). Made for
// each fill and freed after it, so that it is not held while the hierarchy is set up (0.5 KiB
// per particle).
struct RowIndex {
  std::vector<std::uint32_t> row, ref_start, ref;
  std::vector<PetscInt> cols;
};

RowIndex index_rows(const std::vector<PairTangent>& pairs, const Layout& l) {
  const std::size_t nrow = l.rows();
  if (4 * pairs.size() >= (std::size_t{1} << 32))
    throw std::length_error("tangent matrix: more than 2^30 pairs on one rank");
  struct Entry {
    std::uint32_t row, col, ref;  // this rank's row, global column, packed block
  };
  std::vector<Entry> e;
  e.reserve(4 * pairs.size());
  for (std::uint32_t k = 0; k < pairs.size(); ++k) {
    const PairTangent& p = pairs[k];
    const std::uint32_t g[2] = {l.global[p.i], l.global[p.j]};
    for (std::uint32_t side = 0; side < 2; ++side) {
      if (!l.owned[side == 0 ? p.i : p.j]) continue;
      for (std::uint32_t other = 0; other < 2; ++other)
        e.push_back(Entry{g[side] - l.row_begin, g[other], k << 2 | side << 1 | other});
    }
  }
  std::sort(e.begin(), e.end(), [](const Entry& u, const Entry& w) {
    return u.row != w.row ? u.row < w.row : u.col != w.col ? u.col < w.col : u.ref < w.ref;
  });
  RowIndex ix;
  ix.row.assign(nrow + 1, 0);
  std::size_t next = 0;
  for (std::uint32_t r = 0; r < nrow; ++r) {
    const std::uint32_t row = l.row_begin + r;
    ix.row[r] = static_cast<std::uint32_t>(ix.cols.size());
    bool diag_seen = false;
    auto open_col = [&](std::uint32_t col) {
      ix.cols.push_back(static_cast<PetscInt>(col));
      ix.ref_start.push_back(static_cast<std::uint32_t>(ix.ref.size()));
    };
    for (; next < e.size() && e[next].row == r; ++next) {
      const std::uint32_t col = e[next].col;
      if (!diag_seen && col > row) open_col(row), diag_seen = true;
      if (ix.cols.size() == ix.row[r] || ix.cols.back() != static_cast<PetscInt>(col)) open_col(col);
      if (col == row) diag_seen = true;
      ix.ref.push_back(e[next].ref);
    }
    if (!diag_seen) open_col(row);  // a particle without pairs: its ground stiffness only
  }
  ix.row[nrow] = static_cast<std::uint32_t>(ix.cols.size());
  ix.ref_start.push_back(static_cast<std::uint32_t>(ix.ref.size()));
  return ix;
}

/// Block row r into vals [6 rows of 6 nc values, nc: its block columns].
void make_row(const RowIndex& ix, const std::vector<PairTangent>& pairs, const DiagonalBlocks& diag,
              const Layout& l, const double (&scale)[6], std::size_t r, PetscScalar* vals) {
  const PetscInt row = static_cast<PetscInt>(l.row_begin + r);
  const std::size_t nc = ix.row[r + 1] - ix.row[r];
  const std::size_t ld = 6 * nc;  // row-major: 6 rows of 6 nc values
  std::fill(vals, vals + 36 * nc, 0.0);
  for (std::size_t c = 0; c < nc; ++c) {
    const std::size_t k = ix.row[r] + c;
    PetscScalar* v = vals + 6 * c;
    for (std::size_t q = ix.ref_start[k]; q < ix.ref_start[k + 1]; ++q) {
      const std::uint32_t ref = ix.ref[q];
      double K[6][6];
      pairs[ref >> 2].part((ref >> 1) & 1, ref & 1, K);
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) v[ld * i + j] += scale[i] * K[i][j] * scale[j];
    }
    if (ix.cols[k] == row) {
      if (const double* D = diag.block(r))
        for (int i = 0; i < 6; ++i)
          for (int j = 0; j < 6; ++j) v[ld * i + j] += D[6 * i + j];
      else
        for (int i = 0; i < 6; ++i) v[ld * i + i] += diag.ground[6 * r + i];
    }
  }
}


}  // namespace

void fill_aij(Mat P, const std::vector<PairTangent>& pairs, const DiagonalBlocks& diag,
              const Layout& l, const double (&scale)[6]) {
  const auto t0 = std::chrono::steady_clock::now();
  const RowIndex ix = index_rows(pairs, l);
  const double s_index = seconds_since(t0);
  constexpr std::size_t kRows = 4096, kTask = 256;
  const std::size_t nrow = ix.row.size() - 1;
  std::vector<PetscScalar> vals;
  std::vector<std::size_t> at(kRows + 1);  // row r0 + i's values: vals[at[i] .. at[i + 1])
  for (std::size_t r0 = 0; r0 < nrow; r0 += kRows) {
    const std::size_t r1 = std::min(nrow, r0 + kRows);
    at[0] = 0;
    for (std::size_t r = r0; r < r1; ++r) at[r - r0 + 1] = at[r - r0] + 36 * (ix.row[r + 1] - ix.row[r]);
    vals.resize(at[r1 - r0]);
    parallel::for_each_block((r1 - r0 + kTask - 1) / kTask, [&](std::size_t t) {
      for (std::size_t r = r0 + t * kTask; r < std::min(r1, r0 + (t + 1) * kTask); ++r)
        make_row(ix, pairs, diag, l, scale, r, vals.data() + at[r - r0]);
    });
    for (std::size_t r = r0; r < r1; ++r) {
      const PetscInt row = static_cast<PetscInt>(l.row_begin + r);
      FLEXDEM_PETSC(MatSetValuesBlocked(P, 1, &row, static_cast<PetscInt>(ix.row[r + 1] - ix.row[r]),
                                        &ix.cols[ix.row[r]], vals.data() + at[r - r0], INSERT_VALUES));
    }
  }
  const double s_fill = seconds_since(t0) - s_index;
  FLEXDEM_PETSC(MatAssemblyBegin(P, MAT_FINAL_ASSEMBLY));
  FLEXDEM_PETSC(MatAssemblyEnd(P, MAT_FINAL_ASSEMBLY));
  if (std::getenv("FLEXDEM_NEWTON_DEBUG"))
    fmt::print(stderr, "linear solver: P filled in {:.3f} s: rows indexed {:.3f}, values {:.3f}, "
               "assembled {:.3f}\n", seconds_since(t0), s_index, s_fill,
               seconds_since(t0) - s_index - s_fill);
}

void add_upper(Mat A, const std::vector<PairTangent>& pairs, const DiagonalBlocks& diag,
               const Layout& l, const double (&scale)[6]) {
  // Each rank adds the block rows of the particles it owns, the blocks on or above the diagonal
  // (the diagonal block whole).
  PetscScalar blk[2][36];
  double K[12][12];
  for (const PairTangent& p : pairs) {
    const PetscInt g[2] = {static_cast<PetscInt>(l.global[p.i]), static_cast<PetscInt>(l.global[p.j])};
    p.block(K);
    for (int side = 0; side < 2; ++side) {
      const std::uint32_t a = side == 0 ? p.i : p.j;
      if (!l.owned[a]) continue;
      const PetscInt row = g[side];
      for (int other = 0; other < 2; ++other) {
        for (int r = 0; r < 6; ++r)
          for (int c = 0; c < 6; ++c)
            blk[other][6 * r + c] = scale[r] * K[6 * side + r][6 * other + c] * scale[c];
        if (g[other] >= row)
          FLEXDEM_PETSC(MatSetValuesBlocked(A, 1, &row, 1, &g[other], blk[other], ADD_VALUES));
      }
    }
  }
  double b[36];
  for (std::size_t r = 0; r < l.rows(); ++r) {
    if (const double* D = diag.block(r)) {
      std::copy(D, D + 36, b);
    } else {
      std::fill(b, b + 36, 0.0);
      for (int c = 0; c < 6; ++c) b[7 * c] = diag.ground[6 * r + c];
    }
    const PetscInt row = static_cast<PetscInt>(l.row_begin + r);
    FLEXDEM_PETSC(MatSetValuesBlocked(A, 1, &row, 1, &row, b, ADD_VALUES));
  }
  FLEXDEM_PETSC(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY));
  FLEXDEM_PETSC(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY));
}

}  // namespace flexdem::quasi_static
