#pragma once
// Raw access to a SeqAIJ matrix's rows and to the vectors of one product, for flexdem's own
// kernels around PETSc's AIJ matrices (threaded_prolongator.cpp, threaded_operator.cpp). Both
// hold what they got from PETSc for their lifetime and give it back when they go.
#include <petscmat.h>

#include <stdexcept>

namespace flexdem::quasi_static::detail {

/// The AIJ's rows (its own arrays, not copies): row r's entries are [ia[r], ia[r + 1]).
struct Rows {
  Mat a;
  PetscInt n = 0;
  const PetscInt *ia = nullptr, *ja = nullptr;
  const PetscScalar* va = nullptr;
  explicit Rows(Mat m) : a(m) {
    PetscBool done = PETSC_FALSE;
    if (MatGetRowIJ(a, 0, PETSC_FALSE, PETSC_FALSE, &n, &ia, &ja, &done) != 0 || !done)
      throw std::logic_error("SeqAIJ rows: MatGetRowIJ failed");
    if (MatSeqAIJGetArrayRead(a, &va) != 0)
      throw std::logic_error("SeqAIJ rows: MatSeqAIJGetArrayRead failed");
  }
  ~Rows() {
    PetscBool done;
    MatSeqAIJRestoreArrayRead(a, &va);
    MatRestoreRowIJ(a, 0, PETSC_FALSE, PETSC_FALSE, &n, &ia, &ja, &done);
  }
  Rows(const Rows&) = delete;
  Rows& operator=(const Rows&) = delete;
};

/// The arrays of one product y = (w ? w : 0) + op(x), w possibly y itself: x and w read, y written.
struct Arrays {
  Vec x, w, y;
  const PetscScalar* xa = nullptr;
  const PetscScalar* wa = nullptr;
  PetscScalar* ya = nullptr;
  const PetscScalar* base = nullptr;  // w's entries (y's own where w is y), or none
  Arrays(Vec x_, Vec w_, Vec y_) : x(x_), w(w_), y(y_) {
    if (VecGetArrayRead(x, &xa) != 0 || (w && w != y && VecGetArrayRead(w, &wa) != 0) ||
        VecGetArray(y, &ya) != 0)
      throw std::logic_error("SeqAIJ product: a vector's array could not be had");
    base = w == y ? ya : wa;
  }
  ~Arrays() {
    VecRestoreArray(y, &ya);
    if (w && w != y) VecRestoreArrayRead(w, &wa);
    VecRestoreArrayRead(x, &xa);
  }
  Arrays(const Arrays&) = delete;
  Arrays& operator=(const Arrays&) = delete;
};

}  // namespace flexdem::quasi_static::detail
