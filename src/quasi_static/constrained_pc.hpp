#pragma once
// The iterative methods' preconditioner, a PETSc shell with its own context (as PETSc's shell-PC
// examples do): the multigrid preconditioner M of the set-up's tangent (multigrid.hpp), updated
// for the support contacts since the set-up (support_update.hpp), inside the constrained
// preconditioner of projected conjugate gradients (Gould, Hribar & Nocedal, SIAM J. Sci.
// Comput. 23 (2001) 1376): with C the constraints' columns,
//   z = M^-1 r - Z (C^T Z)^-1 C^T M^-1 r,   Z = M^-1 C,
// so that C^T z = 0 for every r. Conjugate gradients on K with it keep every iterate on
// C^T x = 0 and converge to the constrained step K x = r - C lambda. (The orthogonal projection
// of M^-1 r onto C's complement would not do: M^-1 is large along the rigid modes the ground
// stiffness alone holds, and the projected preconditioner took 150 iterations where this takes
// as many as the unconstrained solve.)
#include <petscksp.h>

#include <cstddef>
#include <vector>

#include "core/dense_lu.hpp"
#include "quasi_static/dense_columns.hpp"
#include "quasi_static/multigrid.hpp"
#include "quasi_static/support_update.hpp"
#include "quasi_static/unknowns.hpp"

namespace flexdem::quasi_static {

/// The support update's W of a kept hierarchy: M^-1 u_c in row-interleaved panels over this
/// rank's unknowns (dense_columns.hpp).
struct MultigridColumns {
  using Handle = std::size_t;  // the column of `w`
  using Col = SupportColumn<Handle>;
  using Cols = std::vector<const Col*>;
  const Multigrid* mg = nullptr;
  Unknowns* unknowns = nullptr;
  DenseColumns w = DenseColumns(0);
  Vec u = nullptr, mu = nullptr;  // a column's u and M^-1 u, kept from column to column

  void clear() { w.clear(); }
  void make(Col& c);
  void dots(const Cols& cols, Vec y, std::vector<double>& out) const;
  void column_dots(const Cols& cols, const Col& c, std::vector<double>& out) const;
  void add(const Cols& cols, const std::vector<double>& g, Vec y) const;
  template <class At>
  void dots_at(const Cols& cols, At at, std::vector<double>& out) const;
};

class ConstrainedPC {
 public:
  ConstrainedPC(const std::string& method, Unknowns& unknowns);
  ~ConstrainedPC();
  ConstrainedPC(const ConstrainedPC&) = delete;
  ConstrainedPC& operator=(const ConstrainedPC&) = delete;

  /// Makes `pc` (the KSP's) this shell.
  void attach(PC pc);
  /// The operators the next set-up uses: `op` for the finest level, P for the hierarchy, and the
  /// support springs (all_springs) the set-up's tangent holds.
  void set_operators(Mat op, Mat P) { op_ = op, P_ = P; }
  void set_springs(std::vector<SupportSpring> springs) { springs_ = std::move(springs); }
  /// The constraints' columns C ([k][6 n] SI). With a kept hierarchy (`kept`), M^-1 of the
  /// columns that changed since the last call is made at once (a V-cycle each), else at the
  /// next set-up. Collective.
  void set_constraints(const std::vector<std::vector<double>>& C, bool kept);
  /// Before a solve with a kept hierarchy: the support update for the springs of set_springs,
  /// and Z and C^T Z of the updated preconditioner.
  void update();
  /// The hierarchy anew (after a new pattern): nothing of the old one is held.
  void renew() { mg_.renew(); }

 private:
  static PetscErrorCode setup_cb(PC pc);
  static PetscErrorCode apply_cb(PC pc, Vec r, Vec z);
  void set_up();
  void apply(Vec r, Vec z);
  void factor_gram();

  Unknowns& unknowns_;
  Multigrid mg_;
  SupportUpdate<MultigridColumns> support_;
  Mat op_ = nullptr, P_ = nullptr;       // (owned by the iterative tangent)
  std::vector<SupportSpring> springs_;   // every rank's, at the last assemble
  std::vector<Vec> cvec_;     // the constraints' columns S c, orthonormal, in PETSc's unknowns
  std::vector<Vec> zvec_;     // M^-1 cvec for the current support update
  std::vector<Vec> zbase_;    // M^-1 cvec of the set-up
  std::vector<std::vector<double>> c_raw_;  // the columns as set_constraints last got them
  DenseLU gram_;              // C^T Z
  Vec work_ = nullptr;        // r - C lambda
};

}  // namespace flexdem::quasi_static
