#pragma once
// The unknowns PETSc sees, shared by both tangent inverses: this rank's block rows of a
// distributed vector (6 per particle it owns), with the rotations scaled by a length l.
//
// Units: a rotation's stiffness (k r^2 for a bond, N m/rad) is some 1e-10 of a translation's
// (N/m) at r ~ 1e-5 m, so the matrix in SI units is scaled as badly as the radius squared.
// PETSc solves for (u, l theta) instead: the matrix S K S with S = diag(1, 1, 1, 1/l, 1/l, 1/l),
// the right-hand side S f and the solution S x. The solver's callers see SI units only: [6 n]
// arrays in storage order over the particles the rank holds (quasi_static/layout.hpp).
#include <petscmat.h>
#include <petscvec.h>

#include <vector>

#include "quasi_static/layout.hpp"

namespace flexdem::quasi_static {

class Unknowns {
 public:
  /// `length_m`: l above, for example the mean radius.
  Unknowns(const Layout& layout, double length_m);
  ~Unknowns();
  Unknowns(const Unknowns&) = delete;
  Unknowns& operator=(const Unknowns&) = delete;

  const Layout& layout() const { return layout_; }
  const double (&scale() const)[6] { return scale_; }
  /// A vector of the rows' distribution (block size 6), zeroed: the caller destroys it.
  Vec make_vec() const;
  /// dst[6 r + c] = scale[c] * src[6 a + c] for this rank's rows r (particles a): a vector in SI
  /// units and storage order into PETSc's unknowns.
  void to_local(const std::vector<double>& src, PetscScalar* dst) const;
  void to_vec(const std::vector<double>& src, Vec v) const;
  /// The distributed v at every particle this rank holds (its owned ones and its ghosts, in
  /// storage order), in SI units (S v).
  void gather(Vec v, std::vector<double>& out);

  /// y = K x ([6 n] SI each) for the operator A = S K S of PETSc's unknowns (a matrix or a shell).
  void multiply(Mat A, const std::vector<double>& x, std::vector<double>& y);

  Vec b = nullptr, x = nullptr;  // a right-hand side and a solution

 private:
  const Layout& layout_;
  double scale_[6] = {1, 1, 1, 1, 1, 1};  // S: the unknowns PETSc sees are q_c / scale[c]
  Vec xall_ = nullptr;                    // the held particles' rows, in storage order
  VecScatter toall_ = nullptr;
};

}  // namespace flexdem::quasi_static
