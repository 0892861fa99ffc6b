#pragma once
// Sequential PETSc objects for the tests of flexdem's kernels around PETSc's matrices: a vector
// of uniform random entries, a vector's entries as a std::vector, a matrix row of random
// values, and products compared to rounding.
#include <gtest/gtest.h>

#include <petscmat.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace flexdem::test {

inline Vec random_vec(PetscInt n, std::mt19937_64& rng) {
  Vec v;
  EXPECT_EQ(VecCreateSeq(PETSC_COMM_SELF, n, &v), 0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  PetscScalar* a;
  EXPECT_EQ(VecGetArray(v, &a), 0);
  for (PetscInt k = 0; k < n; ++k) a[k] = u(rng);
  EXPECT_EQ(VecRestoreArray(v, &a), 0);
  return v;
}

inline std::vector<double> values(Vec v) {
  PetscInt n;
  VecGetLocalSize(v, &n);
  const PetscScalar* a;
  VecGetArrayRead(v, &a);
  std::vector<double> out(a, a + n);
  VecRestoreArrayRead(v, &a);
  return out;
}

/// Sets row `row` of A to uniform random values in the columns `cols` (sorted and made unique
/// here).
inline void set_random_row(Mat A, PetscInt row, std::vector<PetscInt> cols, std::mt19937_64& rng) {
  std::sort(cols.begin(), cols.end());
  cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<PetscScalar> v(cols.size());
  for (PetscScalar& x : v) x = u(rng);
  EXPECT_EQ(MatSetValues(A, 1, &row, static_cast<PetscInt>(cols.size()), cols.data(), v.data(),
                         INSERT_VALUES),
            0);
}

/// Each of the products `got` equals `ref`'s to within rel times the largest |entry| of ref's.
inline void expect_close(const std::vector<std::vector<double>>& got,
                         const std::vector<std::vector<double>>& ref, double rel) {
  ASSERT_EQ(got.size(), ref.size());
  for (std::size_t p = 0; p < ref.size(); ++p) {
    double scale = 0;
    for (double v : ref[p]) scale = std::max(scale, std::fabs(v));
    ASSERT_GT(scale, 0.0);
    ASSERT_EQ(got[p].size(), ref[p].size());
    for (std::size_t k = 0; k < ref[p].size(); ++k)
      ASSERT_NEAR(got[p][k], ref[p][k], rel * scale) << "product " << p << " entry " << k;
  }
}

inline void assemble(Mat A) {
  EXPECT_EQ(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY), 0);
  EXPECT_EQ(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY), 0);
}

}  // namespace flexdem::test
