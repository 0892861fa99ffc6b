#include "quasi_static/unknowns.hpp"

#include <cmath>
#include <stdexcept>

#include "quasi_static/petsc_call.hpp"
#include "quasi_static/petsc_env.hpp"

namespace flexdem::quasi_static {

Unknowns::Unknowns(const Layout& layout, double length_m) : layout_(layout) {
  petsc_init();
  if (!(length_m > 0) || !std::isfinite(length_m))
    throw std::logic_error("Unknowns: the rotations' length must be positive");
  for (int c = 3; c < 6; ++c) scale_[c] = 1.0 / length_m;
  const PetscInt nloc = 6 * static_cast<PetscInt>(layout.rows());
  FLEXDEM_PETSC(VecCreateMPI(PETSC_COMM_WORLD, nloc, PETSC_DETERMINE, &b));
  FLEXDEM_PETSC(VecSetBlockSize(b, 6));
  FLEXDEM_PETSC(VecDuplicate(b, &x));
  // The solution's scatter to the rows of the particles this rank holds, in storage order.
  std::vector<PetscInt> rows(layout.global.begin(), layout.global.end());
  IS is;
  FLEXDEM_PETSC(VecCreateSeq(PETSC_COMM_SELF, 6 * static_cast<PetscInt>(rows.size()), &xall_));
  FLEXDEM_PETSC(ISCreateBlock(PETSC_COMM_SELF, 6, static_cast<PetscInt>(rows.size()), rows.data(),
                              PETSC_COPY_VALUES, &is));
  FLEXDEM_PETSC(VecScatterCreate(x, is, xall_, nullptr, &toall_));
  FLEXDEM_PETSC(ISDestroy(&is));
}

Unknowns::~Unknowns() {
  if (toall_) VecScatterDestroy(&toall_);
  if (xall_) VecDestroy(&xall_);
  if (x) VecDestroy(&x);
  if (b) VecDestroy(&b);
}

Vec Unknowns::make_vec() const {
  Vec v;
  FLEXDEM_PETSC(VecDuplicate(b, &v));
  FLEXDEM_PETSC(VecSet(v, 0.0));
  return v;
}

void Unknowns::to_local(const std::vector<double>& src, PetscScalar* dst) const {
  for (std::size_t r = 0; r < layout_.local.size(); ++r)
    for (int c = 0; c < 6; ++c) dst[6 * r + c] = scale_[c] * src[6 * std::size_t{layout_.local[r]} + c];
}

void Unknowns::to_vec(const std::vector<double>& src, Vec v) const {
  PetscScalar* a;
  FLEXDEM_PETSC(VecGetArray(v, &a));
  to_local(src, a);
  FLEXDEM_PETSC(VecRestoreArray(v, &a));
}

void Unknowns::gather(Vec v, std::vector<double>& out) {
  FLEXDEM_PETSC(VecScatterBegin(toall_, v, xall_, INSERT_VALUES, SCATTER_FORWARD));
  FLEXDEM_PETSC(VecScatterEnd(toall_, v, xall_, INSERT_VALUES, SCATTER_FORWARD));
  const PetscScalar* all;
  FLEXDEM_PETSC(VecGetArrayRead(xall_, &all));
  out.resize(6 * layout_.particles());
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = scale_[k % 6] * all[k];
  FLEXDEM_PETSC(VecRestoreArrayRead(xall_, &all));
}

void Unknowns::multiply(Mat A, const std::vector<double>& xs, std::vector<double>& y) {
  PetscScalar* v;
  FLEXDEM_PETSC(VecGetArray(b, &v));
  for (std::size_t r = 0; r < layout_.local.size(); ++r)  // x' = S^-1 x
    for (int c = 0; c < 6; ++c) v[6 * r + c] = xs[6 * std::size_t{layout_.local[r]} + c] / scale_[c];
  FLEXDEM_PETSC(VecRestoreArray(b, &v));
  FLEXDEM_PETSC(MatMult(A, b, x));
  gather(x, y);  // S y'
  for (std::size_t k = 0; k < y.size(); ++k) {  // y = S^-1 y' = K x
    const double sc = scale_[k % 6];
    y[k] /= sc * sc;
  }
}

}  // namespace flexdem::quasi_static
