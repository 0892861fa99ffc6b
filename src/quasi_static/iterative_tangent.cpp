#include "quasi_static/iterative_tangent.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <stdexcept>

#include <fmt/format.h>

#include "core/parallel.hpp"
#include "core/stopwatch.hpp"
#include "quasi_static/petsc_call.hpp"
#include "quasi_static/petsc_env.hpp"
#include "quasi_static/support_update.hpp"
#include "quasi_static/tangent_matrix.hpp"

namespace flexdem::quasi_static {

namespace {

PetscErrorCode operator_mult(Mat M, Vec x, Vec y) {
  void* ctx = nullptr;
  PetscCall(MatShellGetContext(M, &ctx));
  static_cast<const PairOperator*>(ctx)->multiply(x, y);
  return 0;
}

/// A shell matrix of this rank's rows whose product is `op`'s.
Mat operator_shell(const Unknowns& u, PairOperator& op) {
  const PetscInt nloc = 6 * static_cast<PetscInt>(u.layout().rows());
  Mat M;
  FLEXDEM_PETSC(MatCreateShell(PETSC_COMM_WORLD, nloc, nloc, PETSC_DETERMINE, PETSC_DETERMINE, &op, &M));
  FLEXDEM_PETSC(MatShellSetOperation(M, MATOP_MULT, reinterpret_cast<void (*)(void)>(operator_mult)));
  FLEXDEM_PETSC(MatSetBlockSize(M, 6));
  FLEXDEM_PETSC(MatSetOption(M, MAT_SYMMETRIC, PETSC_TRUE));
  return M;
}

}  // namespace

IterativeTangent::IterativeTangent(const Layout& layout, const std::string& method,
                                   const std::vector<double>& px, const std::vector<double>& py,
                                   const std::vector<double>& pz, double rtol, double length_m)
    : method_(method), layout_(layout), unknowns_(layout, length_m) {
  if (method != "cg-gamg" && method != "cg-hypre")
    throw std::logic_error("IterativeTangent: unknown method " + method);
  now_.layout = setup_.layout = &layout_;
  now_.rotation_scale = setup_.rotation_scale = unknowns_.scale()[3];
  FLEXDEM_PETSC(KSPCreate(PETSC_COMM_WORLD, &ksp_));
  FLEXDEM_PETSC(KSPSetType(ksp_, KSPCG));
  // The natural norm sqrt(r^T z): with constraints the residual K x - b converges to the
  // constraints' reaction C lambda, not to zero, while the preconditioned residual z (which
  // lies on C^T z = 0) does go to zero.
  FLEXDEM_PETSC(KSPSetNormType(ksp_, KSP_NORM_NATURAL));
  FLEXDEM_PETSC(KSPSetTolerances(ksp_, rtol, 0.0, PETSC_DEFAULT, 1000));
  FLEXDEM_PETSC(KSPSetResidualHistory(ksp_, nullptr, PETSC_DECIDE, PETSC_TRUE));
  pc_ = std::make_unique<ConstrainedPC>(method, unknowns_);
  // Near-null space: the six rigid-body modes, three translations and three rotations about
  // the centroid (u = e x (x - c), theta = e), orthonormalised. The centroid over every
  // particle (each rank sums its own, in storage order): every rank's rows must turn about the
  // same point.
  double c[3] = {0, 0, 0};
  const double nn = static_cast<double>(layout.total_rows());
  for (std::size_t a = 0; a < px.size(); ++a)
    if (layout.owned[a]) c[0] += px[a] / nn, c[1] += py[a] / nn, c[2] += pz[a] / nn;
  for (double& v : c) v = mpi_sum(v);
  Vec modes[6];
  for (int k = 0; k < 6; ++k) {
    FLEXDEM_PETSC(VecDuplicate(unknowns_.b, &modes[k]));
    PetscScalar* v;
    FLEXDEM_PETSC(VecGetArray(modes[k], &v));
    for (std::size_t r = 0; r < layout.local.size(); ++r) {
      const std::uint32_t a = layout.local[r];
      const double rel[3] = {px[a] - c[0], py[a] - c[1], pz[a] - c[2]};
      double* e = v + 6 * r;
      std::fill(e, e + 6, 0.0);
      if (k < 3) {
        e[k] = 1.0;
      } else {
        const int ax = k - 3;  // e_ax x rel
        const int p1 = (ax + 1) % 3, p2 = (ax + 2) % 3;
        e[p1] = -rel[p2];
        e[p2] = rel[p1];
        e[3 + ax] = length_m;  // theta = 1 in the scaled unknowns l theta
      }
    }
    FLEXDEM_PETSC(VecRestoreArray(modes[k], &v));
  }
  for (int k = 0; k < 6; ++k) {  // modified Gram–Schmidt
    for (int j = 0; j < k; ++j) {
      PetscScalar dot;
      FLEXDEM_PETSC(VecDot(modes[k], modes[j], &dot));
      FLEXDEM_PETSC(VecAXPY(modes[k], -dot, modes[j]));
    }
    FLEXDEM_PETSC(VecNormalize(modes[k], nullptr));
  }
  FLEXDEM_PETSC(MatNullSpaceCreate(PETSC_COMM_WORLD, PETSC_FALSE, 6, modes, &near_null_));
  for (auto& v : modes) FLEXDEM_PETSC(VecDestroy(&v));
  // PETSc options given by the user (test.petsc_options) override the choices above: -ksp_* for
  // the Krylov method, -pc_* for the multigrid preconditioner inside the constrained one.
  FLEXDEM_PETSC(KSPSetFromOptions(ksp_));
  // The hierarchy's finest level: the set-up's tangent without a matrix.
  S0_ = operator_shell(unknowns_, setup_);
  PC pc;
  FLEXDEM_PETSC(KSPGetPC(ksp_, &pc));
  pc_->attach(pc);
}

IterativeTangent::~IterativeTangent() {
  pc_.reset();
  if (P_) MatDestroy(&P_);
  if (S0_) MatDestroy(&S0_);
  if (near_null_) MatNullSpaceDestroy(&near_null_);
  if (ksp_) KSPDestroy(&ksp_);
  if (A_) MatDestroy(&A_);
  now_.slots.reset();  // (their scatters before the vectors they came from)
  setup_.slots.reset();
}

void IterativeTangent::create_P(const std::vector<PairTangent>& pairs) {
  create_blocked(P_, MATAIJ, pairs, layout_);
  // fill_aij gives each row whole, sorted, in one call, into a perfect preallocation: PETSc then
  // copies a row instead of searching each value's place (on one process; the option is
  // SeqAIJ's).
  if (mpi_size() == 1) FLEXDEM_PETSC(MatSetOption(P_, MAT_SORTED_FULL, PETSC_TRUE));
  if (near_null_) FLEXDEM_PETSC(MatSetNearNullSpace(P_, near_null_));
  P_stale_ = false;
  P_fresh_ = true;
}

void IterativeTangent::renew_P() {
  // P and the hierarchy anew for the current pattern, the old ones let go of first: the Krylov
  // method and the multigrid hold references to P, and without this the old P (6 KiB per
  // particle) and its hierarchy lived on beside the new ones until the next set-up.
  FLEXDEM_PETSC(KSPReset(ksp_));
  FLEXDEM_PETSC(KSPSetResidualHistory(ksp_, nullptr, PETSC_DECIDE, PETSC_TRUE));
  pc_->renew();
  // Only P itself still refers to the old P, so that MatDestroy frees it.
  PetscInt refs = 0;
  FLEXDEM_PETSC(PetscObjectGetReference(reinterpret_cast<PetscObject>(P_), &refs));
  if (refs != 1)  // (checked in every build: an old P held on is 6 KiB per particle)
    throw std::logic_error(fmt::format("IterativeTangent: {} references to the old P", refs));
  FLEXDEM_PETSC(MatDestroy(&P_));
  create_P(*now_.pairs);
}

void IterativeTangent::refill_P() {
  if (P_stale_) renew_P();
  // Every value of P's pattern is written by fill_aij (whole rows), so there is nothing to
  // zero; but a new P's values are first touched here on the thread team: MatZeroEntries did it
  // on one thread, and its page faults were the larger part of a fill at 10^6 particles.
  if (P_fresh_) {
    if (mpi_size() == 1) {
      MatInfo info;
      FLEXDEM_PETSC(MatGetInfo(P_, MAT_LOCAL, &info));
      const auto nz = static_cast<std::size_t>(info.nz_allocated);
      PetscScalar* a;
      FLEXDEM_PETSC(MatSeqAIJGetArray(P_, &a));
      constexpr std::size_t kPiece = std::size_t{1} << 21;  // values (16 MiB)
      parallel::for_each_block((nz + kPiece - 1) / kPiece, [&](std::size_t piece) {
        std::fill(a + piece * kPiece, a + std::min(nz, (piece + 1) * kPiece), 0.0);
      });
      FLEXDEM_PETSC(MatSeqAIJRestoreArray(P_, &a));
    }
    P_fresh_ = false;
  }
  fill_aij(P_, *now_.pairs, *now_.diag, layout_, unknowns_.scale());
  setup_.pairs = now_.pairs;  // shared, not copied
  setup_.diag = now_.diag;
  setup_.slots = now_.slots;
  FLEXDEM_PETSC(MatAssemblyBegin(S0_, MAT_FINAL_ASSEMBLY));  // a new state for its users
  FLEXDEM_PETSC(MatAssemblyEnd(S0_, MAT_FINAL_ASSEMBLY));
}

void IterativeTangent::assemble(const Evaluation& ev, const std::vector<double>& ground) {
  assemble_impl(ev, ground, nullptr);
}

void IterativeTangent::assemble_taking(Evaluation& ev, const std::vector<double>& ground) {
  assemble_impl(ev, ground, &ev.pairs);
  std::vector<PairTangent>().swap(ev.pairs);
}

void IterativeTangent::assemble_impl(const Evaluation& ev, const std::vector<double>& ground,
                                     std::vector<PairTangent>* take) {
  std::vector<std::uint64_t> pattern;
  pattern.reserve(ev.pairs.size());
  for (const PairTangent& p : ev.pairs) pattern.push_back((std::uint64_t{p.i} << 32) | p.j);
  // Decided together: a rank's pairs are those with an end in its slab, so a contact candidate
  // that appears in one slab changes one rank's pattern only, and what follows (the slots' ghost
  // scatter) is collective: one rank deciding alone left the other waiting in another
  // collective call for ever.
  const bool new_pattern = mpi_max(!A_ || pattern != pattern_ ? 1.0 : 0.0) > 0.0;
  if (std::getenv("FLEXDEM_NEWTON_DEBUG") && new_pattern)
    fmt::print(stderr, "linear solver: new pattern ({} pairs)\n", ev.pairs.size());
  if (new_pattern) {
    // CG's operator is the current tangent without a matrix: 0.8 KiB per particle where the
    // SBAIJ matrix took 2.2 KiB, and nothing to assemble at each iteration.
    if (!A_) A_ = operator_shell(unknowns_, now_);
    now_.slots = make_slots(ev.pairs, layout_, unknowns_.x);
    if (!P_) {
      create_P(ev.pairs);
      set_up_ = false;
    } else {
      // The kept hierarchy and its P stay those of the set-up's pattern, with its own slots for
      // its finest level, until the next set-up makes them anew for the current one (refill_P).
      P_stale_ = true;
    }
    pattern_ = std::move(pattern);
  }
  if (!set_up_) rebuild_pc_ = true;
  pc_->set_springs(all_springs(ev.springs, layout_));
  const bool fill_P = rebuild_pc_;
  DiagonalBlocks diag = diagonal_blocks(ev, ground, layout_, unknowns_.scale());
  // (For the shell: a new state, so that the Krylov method sees a new operator.)
  FLEXDEM_PETSC(MatAssemblyBegin(A_, MAT_FINAL_ASSEMBLY));
  FLEXDEM_PETSC(MatAssemblyEnd(A_, MAT_FINAL_ASSEMBLY));
  // Taken over from the evaluation (Newton's prepare), else copied: a copy beside the set-up's
  // pairs and the evaluation's own was a third 80 bytes a pair at the peak.
  now_.pairs = take ? std::make_shared<const std::vector<PairTangent>>(std::move(*take))
                    : std::make_shared<const std::vector<PairTangent>>(ev.pairs);
  now_.diag = std::make_shared<const DiagonalBlocks>(std::move(diag));
  if (fill_P) refill_P();
  FLEXDEM_PETSC(KSPSetReusePreconditioner(ksp_, rebuild_pc_ ? PETSC_FALSE : PETSC_TRUE));
  pc_->set_operators(S0_, P_);
  FLEXDEM_PETSC(KSPSetOperators(ksp_, A_, P_));
}

void IterativeTangent::multiply(const std::vector<double>& x, std::vector<double>& y) {
  if (!A_) throw std::logic_error("IterativeTangent::multiply: nothing assembled");
  unknowns_.multiply(A_, x, y);
}

void IterativeTangent::set_rtol(double rtol) {
  PetscInt maxit;
  PetscReal r, a, dt;
  FLEXDEM_PETSC(KSPGetTolerances(ksp_, &r, &a, &dt, &maxit));
  FLEXDEM_PETSC(KSPSetTolerances(ksp_, rtol, a, dt, maxit));
}

void IterativeTangent::set_constraints(const std::vector<std::vector<double>>& C) {
  const bool kept = set_up_ && !rebuild_pc_;
  pc_->set_constraints(C, kept);
  if (!kept) rebuild_pc_ = true;  // Z = M^-1 C is made with the set-up
}

LinearStats IterativeTangent::solve(const std::vector<double>& rhs, std::vector<double>& dq) {
  LinearStats st;
  // (A retry inside the solve refills P from the operator's pair tangents.)
  if (!now_.ready())
    throw std::logic_error("IterativeTangent::solve: no tangent since release_operator(): assemble first");
  unknowns_.to_vec(rhs, unknowns_.b);
  KSPConvergedReason reason = KSP_CONVERGED_ITERATING;
  PetscInt its = 0;
  for (int attempt = 0; attempt < 2; ++attempt) {
    // A kept preconditioner gets three times the iterations of its first solve (and 20): past
    // that a fresh one is cheaper.
    PetscReal rt, at, dt;
    PetscInt mx;
    FLEXDEM_PETSC(KSPGetTolerances(ksp_, &rt, &at, &dt, &mx));
    FLEXDEM_PETSC(KSPSetTolerances(ksp_, rt, at, dt, rebuild_pc_ ? 1000 : 3 * its_fresh_ + 20));
    auto t0 = std::chrono::steady_clock::now();
    FLEXDEM_PETSC(KSPSetUp(ksp_));
    PC pc;
    FLEXDEM_PETSC(KSPGetPC(ksp_, &pc));
    FLEXDEM_PETSC(PCSetUp(pc));
    const bool fresh = rebuild_pc_;
    pc_->update();
    st.refactored = st.refactored || fresh;
    set_up_ = true;
    st.seconds_setup += seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    FLEXDEM_PETSC(KSPSolve(ksp_, unknowns_.b, unknowns_.x));
    st.seconds_solve += seconds_since(t0);
    FLEXDEM_PETSC(KSPGetConvergedReason(ksp_, &reason));
    FLEXDEM_PETSC(KSPGetIterationNumber(ksp_, &its));
    if (reason == KSP_DIVERGED_INDEFINITE_PC) {
      // r^T z no longer positive: rounding, once the natural norm has fallen by 1e6 or more
      // (the constrained preconditioner subtracts the large responses along the modes only the
      // ground stiffness holds). The iterate is then as good as converged.
      PetscReal rn = 0, r0 = 0;
      FLEXDEM_PETSC(KSPGetResidualNorm(ksp_, &rn));
      const PetscReal* hist = nullptr;
      PetscInt nh = 0;
      FLEXDEM_PETSC(KSPGetResidualHistory(ksp_, &hist, &nh));
      if (nh > 0) r0 = hist[0];
      if (nh > 0 && rn <= 1e-6 * r0) reason = KSP_CONVERGED_RTOL;
    }
    st.iterations += static_cast<int>(std::max<PetscInt>(its, 1));
    if (fresh) its_fresh_ = static_cast<int>(its);
    rebuild_pc_ = its > 2 * its_fresh_ + 5;
    if (reason >= 0 || fresh) break;
    // A kept preconditioner that fails (an earlier tangent whose soft modes the supports now
    // hold, e.g. the beam before it rests on them): once more with a fresh one.
    rebuild_pc_ = true;
    refill_P();  // a new state: set up afresh
    pc_->set_operators(S0_, P_);
    FLEXDEM_PETSC(KSPSetOperators(ksp_, A_, P_));
    FLEXDEM_PETSC(KSPSetReusePreconditioner(ksp_, PETSC_FALSE));
  }
  if (reason < 0) {
    PetscReal rn = 0;
    KSPGetResidualNorm(ksp_, &rn);
    throw NumericalError(fmt::format(
        "the linear solve ({}) failed: PETSc reason {} after {} iterations, residual norm {:.3g}{}",
        method_, static_cast<int>(reason), its, rn,
        reason == KSP_DIVERGED_PC_FAILED ? " (the preconditioner failed: a singular tangent, e.g. "
                                           "a particle held by nothing)"
                                         : ""));
  }
  unknowns_.gather(unknowns_.x, dq);
  return st;
}

// ---- Newton's side ----

void IterativeTangent::begin(const std::vector<std::vector<double>>& C, const Dot&) {
  // The constrained step is solved by CG itself (constrained_pc.hpp): no solve per constraint.
  if (!C.empty()) set_constraints(C);
}

void IterativeTangent::prepare(Evaluation& ev, const std::vector<double>& ground, TangentStats&) {
  // The pair tangents taken over (no copy): they are not kept by Newton through the line search.
  assemble_taking(ev, ground);
  std::vector<SelfBlock>().swap(ev.selves);
}

void IterativeTangent::solve(const std::vector<double>& f, double rtol, std::vector<double>& dq,
                             std::vector<double>& fallback, TangentStats& st) {
  fallback.clear();
  set_rtol(rtol);
  const LinearStats ls = solve(f, dq);
  release_operator();  // the next tangent comes with the line search's full step
  st.iterations += ls.iterations;
  st.factorizations += ls.refactored;
  st.seconds_setup += ls.seconds_setup;
  st.seconds_solve += ls.seconds_solve;
}

}  // namespace flexdem::quasi_static
