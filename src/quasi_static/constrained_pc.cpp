#include "quasi_static/constrained_pc.hpp"

#include <chrono>
#include <cstdlib>

#include <fmt/format.h>

#include "core/stopwatch.hpp"
#include "quasi_static/petsc_call.hpp"
#include "quasi_static/petsc_env.hpp"

namespace flexdem::quasi_static {


// ---- The kept hierarchy's support columns ----

template <class At>
void MultigridColumns::dots_at(const Cols& cols, At at, std::vector<double>& out) const {
  // u_c^T v for the local rows at(row) of a vector in PETSc's unknowns (the translations are
  // not scaled), over the ranks.
  const Layout& l = unknowns->layout();
  out.assign(cols.size(), 0.0);
  for (std::size_t r = 0; r < cols.size(); ++r) {
    const Col& c = *cols[r];
    if (!l.owns_row(c.i)) continue;
    const std::size_t t = 6 * std::size_t{c.i - l.row_begin};
    out[r] = c.n[0] * at(t) + c.n[1] * at(t + 1) + c.n[2] * at(t + 2);
  }
  if (!out.empty())
    MPI_Allreduce(MPI_IN_PLACE, out.data(), static_cast<int>(out.size()), MPI_DOUBLE, MPI_SUM,
                  PETSC_COMM_WORLD);
}

void MultigridColumns::dots(const Cols& cols, Vec y, std::vector<double>& out) const {
  const PetscScalar* a;
  FLEXDEM_PETSC(VecGetArrayRead(y, &a));
  dots_at(cols, [a](std::size_t row) { return a[row]; }, out);
  FLEXDEM_PETSC(VecRestoreArrayRead(y, &a));
}

void MultigridColumns::column_dots(const Cols& cols, const Col& c, std::vector<double>& out) const {
  dots_at(cols, [&](std::size_t row) { return w.at(c.w, row); }, out);
}

void MultigridColumns::add(const Cols& cols, const std::vector<double>& g, Vec y) const {
  std::vector<double> gc(w.columns(), 0.0);
  for (std::size_t r = 0; r < cols.size(); ++r) gc[cols[r]->w] = g[r];
  PetscScalar* a;
  FLEXDEM_PETSC(VecGetArray(y, &a));
  w.add_product(gc, a);
  FLEXDEM_PETSC(VecRestoreArray(y, &a));
}

void MultigridColumns::make(Col& c) {
  const Layout& l = unknowns->layout();
  if (w.columns() == 0) w = DenseColumns(6 * l.rows());
  // u and M^-1 u kept from column to column: two new vectors per column were 96 MB of fresh
  // pages each at 10^6 particles.
  if (!u) u = unknowns->make_vec();
  if (!mu) mu = unknowns->make_vec();
  FLEXDEM_PETSC(VecSet(u, 0.0));
  if (l.owns_row(c.i)) {
    PetscScalar* a;
    FLEXDEM_PETSC(VecGetArray(u, &a));
    for (int k = 0; k < 3; ++k) a[6 * (c.i - l.row_begin) + k] = c.n[k];
    FLEXDEM_PETSC(VecRestoreArray(u, &a));
  }
  mg->apply(u, mu);
  const PetscScalar* wa;
  FLEXDEM_PETSC(VecGetArrayRead(mu, &wa));
  c.w = w.add(wa);
  FLEXDEM_PETSC(VecRestoreArrayRead(mu, &wa));
}

// ---- The constrained preconditioner ----

ConstrainedPC::ConstrainedPC(const std::string& method, Unknowns& unknowns)
    : unknowns_(unknowns), mg_(method), support_(MultigridColumns{}) {
  support_.policy().mg = &mg_;
  support_.policy().unknowns = &unknowns_;
}

ConstrainedPC::~ConstrainedPC() {
  for (Vec& v : cvec_) VecDestroy(&v);
  for (Vec& v : zvec_) VecDestroy(&v);
  for (Vec& v : zbase_) VecDestroy(&v);
  if (work_) VecDestroy(&work_);
  MultigridColumns& p = support_.policy();
  if (p.u) VecDestroy(&p.u);
  if (p.mu) VecDestroy(&p.mu);
}

void ConstrainedPC::attach(PC pc) {
  FLEXDEM_PETSC(PCSetType(pc, PCSHELL));
  FLEXDEM_PETSC(PCShellSetContext(pc, this));
  FLEXDEM_PETSC(PCShellSetSetUp(pc, setup_cb));
  FLEXDEM_PETSC(PCShellSetApply(pc, apply_cb));
  FLEXDEM_PETSC(PCShellSetName(pc, "constrained multigrid"));
}

PetscErrorCode ConstrainedPC::setup_cb(PC pc) {
  void* ctx = nullptr;
  PetscCall(PCShellGetContext(pc, &ctx));
  static_cast<ConstrainedPC*>(ctx)->set_up();
  return 0;
}

PetscErrorCode ConstrainedPC::apply_cb(PC pc, Vec r, Vec z) {
  void* ctx = nullptr;
  PetscCall(PCShellGetContext(pc, &ctx));
  static_cast<ConstrainedPC*>(ctx)->apply(r, z);
  return 0;
}

void ConstrainedPC::factor_gram() {
  const std::size_t m = cvec_.size();
  if (m == 0) return;
  std::vector<double> G(m * m);
  for (std::size_t r = 0; r < m; ++r)
    for (std::size_t c = 0; c < m; ++c) {
      PetscScalar v;
      FLEXDEM_PETSC(VecDot(cvec_[r], zvec_[c], &v));
      G[r * m + c] = v;
    }
  if (!gram_.factor(std::move(G), m))
    throw NumericalError("the constrained preconditioner's C^T M^-1 C is singular");
}

void ConstrainedPC::set_up() {
  // The hierarchy set up from P; its finest smoother and residual use op_, the same tangent
  // without a matrix.
  const auto t0 = std::chrono::steady_clock::now();
  mg_.set_up(op_, P_);
  const double s_multigrid = seconds_since(t0);
  support_.reset(springs_, false);  // the touching contacts are in P now
  const std::size_t m = cvec_.size();
  for (Vec& z : zvec_) FLEXDEM_PETSC(VecDestroy(&z));
  for (Vec& z : zbase_) FLEXDEM_PETSC(VecDestroy(&z));
  zvec_.assign(m, nullptr);
  zbase_.assign(m, nullptr);
  for (std::size_t k = 0; k < m; ++k) {
    FLEXDEM_PETSC(VecDuplicate(cvec_[k], &zvec_[k]));
    mg_.apply(cvec_[k], zvec_[k]);
    FLEXDEM_PETSC(VecDuplicate(zvec_[k], &zbase_[k]));
    FLEXDEM_PETSC(VecCopy(zvec_[k], zbase_[k]));
  }
  factor_gram();
  if (std::getenv("FLEXDEM_NEWTON_DEBUG"))
    fmt::print(stderr, "linear solver: set-up {:.3f} s: multigrid {:.3f}, M^-1 of the {} constraints {:.3f}\n",
               seconds_since(t0), s_multigrid, m, seconds_since(t0) - s_multigrid);
}

void ConstrainedPC::apply(Vec r, Vec z) {
  const std::size_t m = cvec_.size();
  if (m == 0) {
    mg_.apply(r, z);
    support_.correct(z);
    return;
  }
  // As z = M^-1 (r - C lambda), lambda = (C^T Z)^-1 Z^T r: the same operator, but M^-1 meets a
  // vector that no longer excites the modes only the ground stiffness holds (C^T M^-1 w = 0).
  // Written as M^-1 r - Z lambda it subtracts two vectors some 1e8 times larger than their
  // difference along those modes, and the rounding left in r^T z misled the Krylov method.
  std::vector<PetscScalar> g(m);
  FLEXDEM_PETSC(VecMDot(r, static_cast<PetscInt>(m), zvec_.data(), g.data()));
  std::vector<double> y(g.begin(), g.end());
  gram_.solve(y);
  for (double& v : y) v = -v;
  FLEXDEM_PETSC(VecCopy(r, work_));
  FLEXDEM_PETSC(VecMAXPY(work_, static_cast<PetscInt>(m), y.data(), cvec_.data()));
  mg_.apply(work_, z);
  support_.correct(z);  // the support contacts since the set-up
}

void ConstrainedPC::update() {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t made = support_.update(springs_);
  if (made > 0 && std::getenv("FLEXDEM_NEWTON_DEBUG"))
    fmt::print(stderr, "linear solver: support update: {} new columns of W in {:.3f} s\n", made,
               seconds_since(t0));
  // Z = (updated M)^-1 C and its Gram matrix C^T Z.
  for (std::size_t j = 0; j < cvec_.size(); ++j) {
    FLEXDEM_PETSC(VecCopy(zbase_[j], zvec_[j]));
    support_.correct(zvec_[j]);
  }
  factor_gram();
}

void ConstrainedPC::set_constraints(const std::vector<std::vector<double>>& C, bool kept_hierarchy) {
  // A kept hierarchy keeps M^-1 of the leading columns that have not changed: the translations
  // in x and y do not depend on the positions, and modified Gram–Schmidt makes a column from
  // those before it, so their orthonormal columns and M^-1 of them have the same bits as at the
  // last call. Only the turns (yaw, roll), which move with the particles, need their V-cycles:
  // two per increment instead of four.
  const bool kept = kept_hierarchy && zbase_.size() == C.size() && cvec_.size() == C.size() &&
                    c_raw_.size() == C.size();
  std::size_t same = 0;
  if (kept)
    while (same < C.size() && C[same] == c_raw_[same]) ++same;
  // The least over the ranks: each compares the particles it holds, and what follows is
  // collective (a rank whose share of a turn did not change still makes that column anew).
  same = static_cast<std::size_t>(-mpi_max(-static_cast<double>(same)));
  for (std::size_t k = same; k < cvec_.size(); ++k) FLEXDEM_PETSC(VecDestroy(&cvec_[k]));
  cvec_.resize(C.size(), nullptr);
  for (std::size_t k = same; k < C.size(); ++k) {
    Vec& v = cvec_[k];
    FLEXDEM_PETSC(VecDuplicate(unknowns_.b, &v));
    unknowns_.to_vec(C[k], v);  // in the unknowns PETSc sees, C^T S x' = 0: the columns S c
    for (std::size_t j = 0; j < k; ++j) {  // modified Gram–Schmidt: the same span, conditioned
      PetscScalar dot;
      FLEXDEM_PETSC(VecDot(v, cvec_[j], &dot));
      FLEXDEM_PETSC(VecAXPY(v, -dot, cvec_[j]));
    }
    FLEXDEM_PETSC(VecNormalize(v, nullptr));
  }
  c_raw_ = C;
  if (!work_) FLEXDEM_PETSC(VecDuplicate(unknowns_.b, &work_));
  if (!kept_hierarchy) return;  // Z = M^-1 C is made with the set-up
  // A kept hierarchy (a new increment, whose constraint vectors moved with the particles): its
  // M^-1 C afresh for the columns that changed, a V-cycle each; the support update corrects
  // them before the next solve.
  for (std::size_t k = same; k < zvec_.size(); ++k) FLEXDEM_PETSC(VecDestroy(&zvec_[k]));
  for (std::size_t k = same; k < zbase_.size(); ++k) FLEXDEM_PETSC(VecDestroy(&zbase_[k]));
  zvec_.resize(C.size(), nullptr);
  zbase_.resize(C.size(), nullptr);
  for (std::size_t k = same; k < C.size(); ++k) {
    FLEXDEM_PETSC(VecDuplicate(unknowns_.b, &zbase_[k]));
    FLEXDEM_PETSC(VecDuplicate(unknowns_.b, &zvec_[k]));
    mg_.apply(cvec_[k], zbase_[k]);
  }
}

}  // namespace flexdem::quasi_static
