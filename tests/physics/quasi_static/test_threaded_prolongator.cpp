// The multigrid's grid transfers on the thread team (quasi_static/threaded_prolongator.hpp): the
// shell applies its AIJ prolongator and the transpose as PETSc's own products do, to rounding,
// and with the same bits on any number of threads.
#include <gtest/gtest.h>

#include <petscksp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "core/parallel.hpp"
#include "quasi_static/petsc_env.hpp"
#include "quasi_static/threaded_prolongator.hpp"
#include "support/petsc_fixtures.hpp"

namespace flexdem {
namespace {

namespace qs = quasi_static;

// A prolongator-like SeqAIJ of 20,000 fine rows onto 1,500 coarse columns: each row reaches a
// few columns near its own place, as a smoothed aggregate's does, and one far away, so that the
// restriction's blocks overlap in the coarse columns they reach.
Mat prolongator_like(std::mt19937_64& rng) {
  const PetscInt nrow = 20000, ncol = 1500;
  Mat A;
  EXPECT_EQ(MatCreateSeqAIJ(PETSC_COMM_SELF, nrow, ncol, 12, nullptr, &A), 0);
  std::uniform_int_distribution<PetscInt> far(0, ncol - 1);
  for (PetscInt i = 0; i < nrow; ++i) {
    std::vector<PetscInt> cols;
    const PetscInt c0 = i * ncol / nrow;
    for (PetscInt d = -4; d <= 4; ++d)
      if (c0 + d >= 0 && c0 + d < ncol) cols.push_back(c0 + d);
    if (i % 3 == 0) cols.push_back(far(rng));
    test::set_random_row(A, i, std::move(cols), rng);
  }
  test::assemble(A);
  return A;
}

using test::random_vec;
using test::values;

// The four products of `M` at (xf on the fine rows, xc on the coarse columns, wf and wc added).
std::vector<std::vector<double>> products(Mat M, Vec xf, Vec xc, Vec wf, Vec wc) {
  Vec yf, yc;
  VecDuplicate(xf, &yf);
  VecDuplicate(xc, &yc);
  std::vector<std::vector<double>> out;
  EXPECT_EQ(MatMult(M, xc, yf), 0);  // interpolation
  out.push_back(values(yf));
  EXPECT_EQ(MatMultAdd(M, xc, wf, yf), 0);
  out.push_back(values(yf));
  EXPECT_EQ(MatMultTranspose(M, xf, yc), 0);  // restriction
  out.push_back(values(yc));
  EXPECT_EQ(MatMultTransposeAdd(M, xf, wc, yc), 0);
  out.push_back(values(yc));
  VecCopy(wc, yc);  // in place: y = y + P^T x
  EXPECT_EQ(MatMultTransposeAdd(M, xf, yc, yc), 0);
  out.push_back(values(yc));
  VecDestroy(&yf);
  VecDestroy(&yc);
  return out;
}

// The AIJ, its shell and the vectors of the products.
struct Transfers {
  std::mt19937_64 rng;
  Mat A, S;
  Vec xf, wf, xc, wc;
  explicit Transfers(std::uint64_t seed) : rng(seed) {
    A = prolongator_like(rng);
    xf = random_vec(20000, rng), wf = random_vec(20000, rng);
    xc = random_vec(1500, rng), wc = random_vec(1500, rng);
    S = qs::make_threaded_prolongator(A);
  }
  ~Transfers() {
    for (Vec* v : {&xf, &wf, &xc, &wc}) VecDestroy(v);
    MatDestroy(&S);
    MatDestroy(&A);
  }
  std::vector<std::vector<double>> of(Mat M) { return products(M, xf, xc, wf, wc); }
};

TEST(QuasiStaticThreadedProlongator, applies_the_aij_and_its_transpose_as_petsc_does) {
  qs::petsc_init();
  if (qs::mpi_size() != 1) GTEST_SKIP() << "a SeqAIJ test: one process";
  Transfers t(3);
  test::expect_close(t.of(t.S), t.of(t.A), 1e-14);
  // The shell holds its own reference to the AIJ, and lets it go with itself.
  PetscInt refs = 0;
  PetscObjectGetReference(reinterpret_cast<PetscObject>(t.A), &refs);
  EXPECT_EQ(refs, 2);
  MatDestroy(&t.S);
  PetscObjectGetReference(reinterpret_cast<PetscObject>(t.A), &refs);
  EXPECT_EQ(refs, 1);
}

TEST(QuasiStaticThreadedProlongator, has_the_same_bits_on_any_number_of_threads) {
  qs::petsc_init();
  if (qs::mpi_size() != 1) GTEST_SKIP() << "a SeqAIJ test: one process";
  Transfers s(4);
  std::vector<std::vector<std::vector<double>>> runs;
  for (int t = 1; t <= 3; ++t) {
    const parallel::ScopedThreads team(t);
    runs.push_back(s.of(s.S));
  }
  for (std::size_t r = 1; r < runs.size(); ++r)
    for (std::size_t p = 0; p < runs[0].size(); ++p)
      for (std::size_t k = 0; k < runs[0][p].size(); ++k)
        ASSERT_EQ(runs[r][p][k], runs[0][p][k])
            << (r + 1) << " threads against 1: product " << p << " entry " << k;
}

TEST(QuasiStaticThreadedProlongator, refuses_a_matrix_that_is_not_seqaij) {
  qs::petsc_init();
  Mat D;
  ASSERT_EQ(MatCreateDense(PETSC_COMM_SELF, 4, 2, 4, 2, nullptr, &D), 0);
  test::assemble(D);
  EXPECT_THROW(qs::make_threaded_prolongator(D), std::logic_error);
  MatDestroy(&D);
}

}  // namespace
}  // namespace flexdem
