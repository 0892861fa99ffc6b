#include "quasi_static/factored_tangent.hpp"

#include <chrono>
#include <cstdlib>
#include <stdexcept>

#include <fmt/format.h>

#include "core/dense_lu.hpp"
#include "core/stopwatch.hpp"
#include "quasi_static/pair_operator.hpp"
#include "quasi_static/petsc_call.hpp"
#include "quasi_static/petsc_env.hpp"
#include "quasi_static/tangent_matrix.hpp"

namespace flexdem::quasi_static {


// ---- The factor's support columns ----

void FactorColumns::make(Col& c) {
  std::vector<double> e(6 * owner->layout_.particles(), 0.0);
  for (int k = 0; k < 3; ++k) e[6 * owner->local_of(c.i) + k] = c.n[k];
  owner->substitute(e, c.w);
}

void FactorColumns::dots(const Cols& cols, const std::vector<double>& y, std::vector<double>& out) const {
  out.resize(cols.size());
  for (std::size_t r = 0; r < cols.size(); ++r) {
    const Col& c = *cols[r];
    const double* yi = &y[6 * owner->local_of(c.i)];
    out[r] = c.n[0] * yi[0] + c.n[1] * yi[1] + c.n[2] * yi[2];
  }
}

void FactorColumns::column_dots(const Cols& cols, const Col& c, std::vector<double>& out) const {
  dots(cols, c.w, out);
}

void FactorColumns::add(const Cols& cols, const std::vector<double>& g, std::vector<double>& y) const {
  for (std::size_t r = 0; r < cols.size(); ++r) {
    const std::vector<double>& w = cols[r]->w;
    const double gr = g[r];
    for (std::size_t k = 0; k < y.size(); ++k) y[k] += gr * w[k];
  }
}

// ---- The factored tangent ----

FactoredTangent::FactoredTangent(const Layout& layout, double rtol, double length_m)
    : layout_(layout), unknowns_(layout, length_m), support_(FactorColumns{}) {
  support_.policy().owner = this;
  if (layout.particles() != layout.total_rows())
    throw std::logic_error("FactoredTangent: the factor's support update needs every particle on each rank");
  row_local_.resize(layout.particles());
  for (std::size_t a = 0; a < layout.particles(); ++a) row_local_[layout.global[a]] = static_cast<std::uint32_t>(a);
  // The factor itself is what Newton uses (factor, apply); the KSP only makes it.
  FLEXDEM_PETSC(KSPCreate(PETSC_COMM_WORLD, &ksp_));
  PC pc;
  FLEXDEM_PETSC(KSPGetPC(ksp_, &pc));
  FLEXDEM_PETSC(KSPSetType(ksp_, KSPCG));
  FLEXDEM_PETSC(KSPSetNormType(ksp_, KSP_NORM_UNPRECONDITIONED));
  FLEXDEM_PETSC(KSPSetTolerances(ksp_, rtol, 0.0, PETSC_DEFAULT, 200));
  FLEXDEM_PETSC(PCSetType(pc, PCCHOLESKY));
  FLEXDEM_PETSC(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS));
  // PETSc options given by the user (test.petsc_options) override the choices above.
  FLEXDEM_PETSC(KSPSetFromOptions(ksp_));
}

FactoredTangent::~FactoredTangent() {
  if (ksp_) KSPDestroy(&ksp_);
  if (A_) MatDestroy(&A_);
}

void FactoredTangent::assemble(const Evaluation& ev, const std::vector<double>& ground) {
  std::vector<std::uint64_t> pattern;
  pattern.reserve(ev.pairs.size());
  for (const PairTangent& p : ev.pairs) pattern.push_back((std::uint64_t{p.i} << 32) | p.j);
  // Decided together: what follows (the new matrix) is collective.
  const bool new_pattern = mpi_max(!A_ || pattern != pattern_ ? 1.0 : 0.0) > 0.0;
  if (new_pattern) {
    // The tangent's upper triangle (SBAIJ): a third of the memory of the full AIJ matrix.
    if (A_) FLEXDEM_PETSC(MatDestroy(&A_));
    create_blocked(A_, MATSBAIJ, ev.pairs, layout_);
    FLEXDEM_PETSC(MatSetOption(A_, MAT_IGNORE_LOWER_TRIANGULAR, PETSC_TRUE));
    // The tangent is definite (the laws' material tangents are semi-definite, the ground
    // stiffness makes the sum definite): MUMPS then factors without pivoting (its SYM = 1).
    FLEXDEM_PETSC(MatSetOption(A_, MAT_SPD, PETSC_TRUE));
    pattern_ = std::move(pattern);
  } else {
    FLEXDEM_PETSC(MatZeroEntries(A_));
  }
  add_upper(A_, ev.pairs, diagonal_blocks(ev, ground, layout_, unknowns_.scale()), layout_,
            unknowns_.scale());
  // The factor of the next set-up is made for this matrix.
  FLEXDEM_PETSC(KSPSetReusePreconditioner(ksp_, PETSC_FALSE));
  FLEXDEM_PETSC(KSPSetOperators(ksp_, A_, A_));
  factor_valid_ = false;
}

void FactoredTangent::factor(const Evaluation& ev, const std::vector<double>& ground,
                             const std::vector<std::vector<double>>& kept_rhs) {
  assemble(ev, ground);
  FLEXDEM_PETSC(KSPSetUp(ksp_));
  PC pc;
  FLEXDEM_PETSC(KSPGetPC(ksp_, &pc));
  FLEXDEM_PETSC(PCSetUp(pc));
  PCFailedReason why = PC_NOERROR;
  FLEXDEM_PETSC(PCGetFailedReason(pc, &why));
  if (why != PC_NOERROR)
    throw NumericalError(fmt::format(
        "the Cholesky factorisation of the tangent failed (PETSc reason {}): a singular tangent, "
        "e.g. a particle held by nothing",
        static_cast<int>(why)));
  FLEXDEM_PETSC(PCFactorGetMatrix(pc, &F_));
  factor_valid_ = true;
  support_.reset(all_springs(ev.springs, layout_), true);
  kept_.assign(kept_rhs.size(), {});
  // The columns the next iterations need for certain, in one solve: W of every touching contact
  // (a Hertz contact's stiffness changes with its overlap at every iteration) and the kept
  // right-hand sides.
  std::vector<std::vector<double>> units;
  std::vector<const std::vector<double>*> rhs;
  std::vector<std::vector<double>*> out;
  units.reserve(support_.columns().size());
  for (auto& col : support_.columns()) {
    if (col.k_ref == 0.0) continue;
    std::vector<double>& e = units.emplace_back(6 * layout_.particles(), 0.0);
    for (int k = 0; k < 3; ++k) e[6 * local_of(col.i) + k] = col.n[k];
    rhs.push_back(&e);
    out.push_back(&col.w);
    col.made = true;
  }
  for (std::size_t k = 0; k < kept_rhs.size(); ++k) {
    rhs.push_back(&kept_rhs[k]);
    out.push_back(&kept_[k]);
  }
  substitute_many(rhs, out);
}

void FactoredTangent::update_supports(const Evaluation& ev) {
  support_.update(all_springs(ev.springs, layout_));
}

void FactoredTangent::substitute(const std::vector<double>& rhs, std::vector<double>& out) {
  unknowns_.to_vec(rhs, unknowns_.b);
  FLEXDEM_PETSC(MatSolve(F_, unknowns_.b, unknowns_.x));
  ++substitutions_;
  unknowns_.gather(unknowns_.x, out);
}

void FactoredTangent::substitute_many(const std::vector<const std::vector<double>*>& rhs,
                                      const std::vector<std::vector<double>*>& out) {
  const PetscInt nk = static_cast<PetscInt>(rhs.size());
  if (nk == 0) return;
  if (nk == 1) return substitute(*rhs[0], *out[0]);
  const PetscInt nloc = 6 * static_cast<PetscInt>(layout_.rows());
  Mat B, X;
  FLEXDEM_PETSC(MatCreateDense(PETSC_COMM_WORLD, nloc, PETSC_DECIDE, PETSC_DETERMINE, nk, nullptr, &B));
  FLEXDEM_PETSC(MatCreateDense(PETSC_COMM_WORLD, nloc, PETSC_DECIDE, PETSC_DETERMINE, nk, nullptr, &X));
  PetscScalar* v;
  PetscInt lda;
  FLEXDEM_PETSC(MatDenseGetLDA(B, &lda));
  FLEXDEM_PETSC(MatDenseGetArray(B, &v));
  for (PetscInt k = 0; k < nk; ++k) unknowns_.to_local(*rhs[k], v + k * lda);
  FLEXDEM_PETSC(MatDenseRestoreArray(B, &v));
  FLEXDEM_PETSC(MatMatSolve(F_, B, X));
  ++substitutions_;
  for (PetscInt k = 0; k < nk; ++k) {
    Vec col;
    FLEXDEM_PETSC(MatDenseGetColumnVecRead(X, k, &col));
    FLEXDEM_PETSC(VecCopy(col, unknowns_.x));
    FLEXDEM_PETSC(MatDenseRestoreColumnVecRead(X, k, &col));
    unknowns_.gather(unknowns_.x, *out[k]);
  }
  FLEXDEM_PETSC(MatDestroy(&B));
  FLEXDEM_PETSC(MatDestroy(&X));
}

void FactoredTangent::apply(const std::vector<double>& rhs, std::vector<double>& out) {
  substitute(rhs, out);
  support_.correct(out);
}

void FactoredTangent::apply_kept(std::size_t key, const std::vector<double>& rhs, std::vector<double>& out) {
  if (key >= kept_.size()) kept_.resize(key + 1);
  if (kept_[key].empty()) substitute(rhs, kept_[key]);
  out = kept_[key];
  support_.correct(out);
}

void FactoredTangent::multiply(const std::vector<double>& x, std::vector<double>& y) {
  if (!A_) throw std::logic_error("FactoredTangent::multiply: nothing assembled");
  unknowns_.multiply(A_, x, y);
}

double FactoredTangent::dot_owned(const std::vector<double>& c, const std::vector<double>& v) const {
  double s = 0;
  for (std::size_t a = 0; a < layout_.particles(); ++a) {
    if (!layout_.owned[a]) continue;
    for (int d = 0; d < 6; ++d) s += c[6 * a + d] * v[6 * a + d];
  }
  return mpi_sum(s);
}

// ---- Newton's side ----

void FactoredTangent::begin(const std::vector<std::vector<double>>& C, const Dot& dot) {
  C_ = C;
  Z_.assign(C.size(), {});
  dot_ = dot;
  secants_.forget_point();  // a new system: its residuals start afresh
  // A new system starts on the kept factor, whatever the last step of the previous one asked.
  refactor_ = false;
  since_factor_ = 0;
}

void FactoredTangent::prepare(Evaluation& ev, const std::vector<double>& ground, TangentStats& st) {
  // A new factor only when there is none or the last step's rate was poor.
  if (needs_tangent()) {
    factor(ev, ground, C_);
    std::vector<PairTangent>().swap(ev.pairs);  // in the factor now: not kept
    std::vector<SelfBlock>().swap(ev.selves);
    ++st.factorizations;
    if (std::getenv("FLEXDEM_NEWTON_DEBUG"))
      fmt::print(stderr, "factored tangent: factor ({} support springs)\n", ev.springs.size());
    refactor_ = false;
    since_factor_ = 0;
    secants_.clear();
  }
  update_supports(ev);
}

void FactoredTangent::solve(const std::vector<double>& f, double, std::vector<double>& dq,
                            std::vector<double>& fallback, TangentStats& st) {
  const auto t0 = std::chrono::steady_clock::now();
  const int subs = substitutions_;
  apply(f, dq);
  const std::size_t K = C_.size();
  for (std::size_t k = 0; k < K; ++k) apply_kept(k, C_[k], Z_[k]);
  st.iterations += substitutions_ - subs;
  ++since_factor_;
  if (K > 0) {
    // The range-space step of the KKT system [K C; C^T 0]: dq <- dq - Z S^-1 C^T dq.
    std::vector<double> S(K * K), g(K);
    for (std::size_t k = 0; k < K; ++k) g[k] = dot_owned(C_[k], dq);
    for (std::size_t r = 0; r < K; ++r)
      for (std::size_t k = 0; k < K; ++k) S[r * K + k] = dot_owned(C_[r], Z_[k]);
    DenseLU lu;
    if (!lu.factor(std::move(S), K))
      throw NumericalError("the static solve's constraints are singular for the factored tangent");
    lu.solve(g);
    for (std::size_t c = 0; c < dq.size(); ++c)
      for (std::size_t k = 0; k < K; ++k) dq[c] -= Z_[k][c] * g[k];
  }
  // The factor's step corrected by the secants of the last iterations; the plain one is kept in
  // case the corrected one does worse.
  fallback = dq;
  if (!secants_.correct(f, dq, dot_)) fallback.clear();
  st.seconds_solve += seconds_since(t0);
}

void FactoredTangent::taken(const std::vector<double>& q, const std::vector<double>& q_next,
                            double alpha, double before, double after, bool fell_back) {
  if (fell_back) secants_.drop_pairs();
  // A stale factor: modified Newton contracts by what P leaves out of the tangent; when a full
  // step does worse than kRefactorRatio, the next iteration factors afresh. (A step the line
  // search shortened is held back by a contact, which the support update of the next iteration
  // takes in without a new factor.)
  if (since_factor_ > 0 && alpha == 1.0 && after > kRefactorRatio * before) refactor_ = true;
  step_.resize(q.size());
  for (std::size_t c = 0; c < q.size(); ++c) step_[c] = q_next[c] - q[c];  // the step taken
  secants_.accepted(step_);
}

void FactoredTangent::rejected(bool refresh, bool fell_back) {
  if (fell_back) secants_.drop_pairs();
  if (refresh) refactor_ = true;
  secants_.forget_point();
}

}  // namespace flexdem::quasi_static
