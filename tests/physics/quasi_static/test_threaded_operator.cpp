// The multigrid's coarse-level operators on the thread team (quasi_static/threaded_operator.hpp):
// the shell multiplies by its AIJ and forms the residual as PETSc does, to rounding, with the
// same bits on any number of threads, and a GAMG hierarchy with its levels wrapped
// preconditions as the unwrapped one.
#include <gtest/gtest.h>

#include <petscksp.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/parallel.hpp"
#include "quasi_static/petsc_env.hpp"
#include "quasi_static/threaded_operator.hpp"
#include "support/petsc_fixtures.hpp"

namespace flexdem {
namespace {

namespace qs = quasi_static;

// A square SeqAIJ of 6 x 6 blocks, as GAMG's coarse levels are: 3,000 block rows, each with its
// diagonal block and a few neighbours, and every seventh row of one block with an extra entry
// (a row whose columns differ from its block's, so that groups of other sizes occur too).
Mat blocked_like(std::mt19937_64& rng) {
  const PetscInt nb = 3000, n = 6 * nb;
  Mat A;
  EXPECT_EQ(MatCreateSeqAIJ(PETSC_COMM_SELF, n, n, 60, nullptr, &A), 0);
  std::uniform_int_distribution<PetscInt> far(0, nb - 1);
  for (PetscInt b = 0; b < nb; ++b) {
    std::vector<PetscInt> blocks = {b};
    for (PetscInt d : {-2, -1, 1, 2})
      if (b + d >= 0 && b + d < nb) blocks.push_back(b + d);
    blocks.push_back(far(rng));
    std::sort(blocks.begin(), blocks.end());
    blocks.erase(std::unique(blocks.begin(), blocks.end()), blocks.end());
    for (PetscInt r = 6 * b; r < 6 * b + 6; ++r) {
      std::vector<PetscInt> cols;
      for (PetscInt c : blocks)
        for (PetscInt k = 0; k < 6; ++k) cols.push_back(6 * c + k);
      if (r % 7 == 0) cols.push_back((r * 13 + 5) % n);
      test::set_random_row(A, r, std::move(cols), rng);
    }
  }
  test::assemble(A);
  return A;
}

using test::random_vec;
using test::values;

// A x and b - A x of the matrix M.
std::vector<std::vector<double>> products(Mat M, Vec x, Vec b) {
  Vec y;
  VecDuplicate(x, &y);
  std::vector<std::vector<double>> out;
  EXPECT_EQ(MatMult(M, x, y), 0);
  out.push_back(values(y));
  EXPECT_EQ(MatResidual(M, b, x, y), 0);
  out.push_back(values(y));
  VecDestroy(&y);
  return out;
}

struct Sample {
  std::mt19937_64 rng{5};
  Mat A = nullptr, S = nullptr;
  Vec x = nullptr, b = nullptr;
  Sample() {
    A = blocked_like(rng);
    x = random_vec(18000, rng), b = random_vec(18000, rng);
    S = qs::make_threaded_operator(A);
  }
  ~Sample() {
    VecDestroy(&x), VecDestroy(&b);
    MatDestroy(&S), MatDestroy(&A);
  }
};

TEST(QuasiStaticThreadedOperator, multiplies_and_forms_the_residual_as_petsc_does) {
  qs::petsc_init();
  if (qs::mpi_size() != 1) GTEST_SKIP() << "a SeqAIJ test: one process";
  Sample s;
  test::expect_close(products(s.S, s.x, s.b), products(s.A, s.x, s.b), 1e-14);
  PetscInt refs = 0;
  PetscObjectGetReference(reinterpret_cast<PetscObject>(s.A), &refs);
  EXPECT_EQ(refs, 2) << "the shell holds its own reference to the AIJ";
}

TEST(QuasiStaticThreadedOperator, has_the_same_bits_on_any_number_of_threads) {
  qs::petsc_init();
  if (qs::mpi_size() != 1) GTEST_SKIP() << "a SeqAIJ test: one process";
  Sample s;
  std::vector<std::vector<std::vector<double>>> runs;
  for (int t = 1; t <= 3; ++t) {
    const parallel::ScopedThreads team(t);
    runs.push_back(products(s.S, s.x, s.b));
  }
  EXPECT_EQ(runs[1], runs[0]);
  EXPECT_EQ(runs[2], runs[0]);
}

TEST(QuasiStaticThreadedOperator, refuses_a_matrix_that_is_not_square_seqaij) {
  qs::petsc_init();
  Mat D;
  ASSERT_EQ(MatCreateDense(PETSC_COMM_SELF, 4, 4, 4, 4, nullptr, &D), 0);
  test::assemble(D);
  EXPECT_THROW(qs::make_threaded_operator(D), std::logic_error);
  MatDestroy(&D);
  Mat R;
  ASSERT_EQ(MatCreateSeqAIJ(PETSC_COMM_SELF, 4, 3, 1, nullptr, &R), 0);
  test::assemble(R);
  EXPECT_THROW(qs::make_threaded_operator(R), std::logic_error);
  MatDestroy(&R);
}

// The 7-point Laplacian of a 24^3 grid plus a small shift: SPD, and GAMG makes several levels
// of it.
Mat laplacian(PetscInt m) {
  const PetscInt n = m * m * m;
  Mat A;
  EXPECT_EQ(MatCreateSeqAIJ(PETSC_COMM_SELF, n, n, 7, nullptr, &A), 0);
  for (PetscInt i = 0; i < m; ++i)
    for (PetscInt j = 0; j < m; ++j)
      for (PetscInt k = 0; k < m; ++k) {
        const PetscInt r = (i * m + j) * m + k;
        std::vector<PetscInt> c = {r};
        std::vector<PetscScalar> v = {6.01};
        auto nb = [&](PetscInt ii, PetscInt jj, PetscInt kk) {
          if (ii < 0 || jj < 0 || kk < 0 || ii >= m || jj >= m || kk >= m) return;
          c.push_back((ii * m + jj) * m + kk), v.push_back(-1.0);
        };
        nb(i - 1, j, k), nb(i + 1, j, k), nb(i, j - 1, k), nb(i, j + 1, k), nb(i, j, k - 1),
            nb(i, j, k + 1);
        EXPECT_EQ(MatSetValues(A, 1, &r, static_cast<PetscInt>(c.size()), c.data(), v.data(),
                               INSERT_VALUES),
                  0);
      }
  test::assemble(A);
  return A;
}

TEST(QuasiStaticThreadedOperator, wrapped_gamg_levels_precondition_as_the_unwrapped_ones) {
  qs::petsc_init();
  if (qs::mpi_size() != 1) GTEST_SKIP() << "a SeqAIJ test: one process";
  Mat A = laplacian(24);
  PC pc;
  ASSERT_EQ(PCCreate(PETSC_COMM_SELF, &pc), 0);
  ASSERT_EQ(PCSetType(pc, PCGAMG), 0);
  ASSERT_EQ(PCSetOperators(pc, A, A), 0);
  ASSERT_EQ(PCSetUp(pc), 0);
  PetscInt levels = 0;
  ASSERT_EQ(PCMGGetLevels(pc, &levels), 0);
  ASSERT_GE(levels, 3) << "no level between the finest and the coarsest to wrap";
  std::mt19937_64 rng(9);
  Vec r = random_vec(24 * 24 * 24, rng), z;
  VecDuplicate(r, &z);
  ASSERT_EQ(PCApply(pc, r, z), 0);
  const std::vector<double> ref = values(z);

  const int wrapped = qs::thread_level_operators(pc, 1);
  EXPECT_EQ(wrapped, levels - 2);
  for (PetscInt l = 1; l + 1 < levels; ++l) {
    KSP smoother;
    Mat Am, Pm;
    PCMGGetSmoother(pc, l, &smoother);
    KSPGetOperators(smoother, &Am, &Pm);
    PetscBool shell = PETSC_FALSE, aij = PETSC_FALSE;
    PetscObjectTypeCompare(reinterpret_cast<PetscObject>(Am), MATSHELL, &shell);
    PetscObjectTypeCompare(reinterpret_cast<PetscObject>(Pm), MATSEQAIJ, &aij);
    EXPECT_TRUE(shell && aij) << "level " << l;
  }
  ASSERT_EQ(PCApply(pc, r, z), 0);
  const std::vector<double> got = values(z);
  double scale = 0, worst = 0;
  for (std::size_t k = 0; k < ref.size(); ++k)
    scale = std::max(scale, std::fabs(ref[k])), worst = std::max(worst, std::fabs(got[k] - ref[k]));
  EXPECT_LT(worst, 1e-10 * scale);

  EXPECT_EQ(qs::unthread_level_operators(pc), wrapped);
  for (PetscInt l = 1; l + 1 < levels; ++l) {
    KSP smoother;
    Mat Am;
    PCMGGetSmoother(pc, l, &smoother);
    KSPGetOperators(smoother, &Am, nullptr);
    PetscBool aij = PETSC_FALSE;
    PetscObjectTypeCompare(reinterpret_cast<PetscObject>(Am), MATSEQAIJ, &aij);
    EXPECT_TRUE(aij) << "level " << l << " did not get its AIJ back";
  }
  EXPECT_EQ(qs::unthread_level_operators(pc), 0);
  VecDestroy(&r), VecDestroy(&z);
  PCDestroy(&pc);
  MatDestroy(&A);
}

}  // namespace
}  // namespace flexdem
