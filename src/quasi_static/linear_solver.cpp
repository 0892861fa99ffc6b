#include "quasi_static/linear_solver.hpp"

#include <petscksp.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <numeric>
#include <stdexcept>

#include <fmt/format.h>

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

#include "core/errors.hpp"

namespace flexdem::quasi_static {

namespace {

// cholesky: a CG solve preconditioned by an old factor that takes more iterations than this
// triggers a new factorisation at the next assembly.
constexpr int kRefactorIterations = 25;

void check(PetscErrorCode rc, const char* what) {
  if (rc != 0) throw NumericalError(fmt::format("PETSc: {} failed with error code {}", what, rc));
}
#define FLEXDEM_PETSC(call) check((call), #call)

bool g_initialised = false;

// OpenMPI keeps (and never frees) what MPI_Init and MPI_Finalize allocate; under
// AddressSanitizer those allocations are left out of the leak report, ours are not.
struct LeakCheckOff {
#if defined(__SANITIZE_ADDRESS__)
  LeakCheckOff() { __lsan_disable(); }
  ~LeakCheckOff() { __lsan_enable(); }
#endif
};

void finalize_at_exit() {
  PetscBool fin = PETSC_FALSE;
  PetscFinalized(&fin);
  [[maybe_unused]] const LeakCheckOff off;
  if (!fin) PetscFinalize();
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

void petsc_init(const std::string& options) {
  if (!g_initialised) {
    // flexdem handles SIGINT / SIGTERM itself (app/interrupt.hpp); PETSc's handlers stay off.
    FLEXDEM_PETSC(PetscOptionsSetValue(nullptr, "-no_signal_handler", nullptr));
    {
      [[maybe_unused]] const LeakCheckOff off;
      FLEXDEM_PETSC(PetscInitializeNoArguments());
    }
    std::atexit(finalize_at_exit);
    g_initialised = true;
  }
  if (!options.empty()) FLEXDEM_PETSC(PetscOptionsInsertString(nullptr, options.c_str()));
}

int mpi_rank() {
  petsc_init();
  int r = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &r);
  return r;
}

int mpi_size() {
  petsc_init();
  int n = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &n);
  return n;
}

double mpi_sum(double v) {
  if (mpi_size() == 1) return v;
  double out = 0;
  MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  return out;
}

double mpi_max(double v) {
  if (mpi_size() == 1) return v;
  double out = 0;
  MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
  return out;
}

const std::vector<std::string>& linear_methods() {
  static const std::vector<std::string> m = {"auto", "cholesky", "cg-gamg", "cg-hypre"};
  return m;
}

Layout slab_layout(const std::vector<double>& x) {
  const std::size_t n = x.size();
  const int ranks = mpi_size(), rank = mpi_rank();
  Layout l;
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  // Sorted by x, ties by storage index: the same order on every rank.
  std::stable_sort(order.begin(), order.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return x[a] < x[b]; });
  l.global.resize(n);
  for (std::size_t g = 0; g < n; ++g) l.global[order[g]] = static_cast<std::uint32_t>(g);
  l.rank_begin.resize(ranks + 1);
  for (int r = 0; r <= ranks; ++r)
    l.rank_begin[r] = static_cast<std::uint32_t>(n * static_cast<std::size_t>(r) / ranks);
  l.row_begin = l.rank_begin[rank], l.row_end = l.rank_begin[rank + 1];
  l.owned.assign(n, 0);
  for (std::uint32_t g = l.row_begin; g < l.row_end; ++g) {
    l.local.push_back(order[g]);
    l.owned[order[g]] = 1;
  }
  return l;
}

struct LinearSolver::Impl {
  const Layout& layout;
  bool symmetric = false;  // SBAIJ (upper triangle) for Cholesky
  Mat A = nullptr;
  Vec b = nullptr, x = nullptr, xall = nullptr;
  VecScatter toall = nullptr;
  KSP ksp = nullptr;
  MatNullSpace near_null = nullptr;
  std::vector<std::uint64_t> pattern;  // the pairs the matrix was preallocated for
  bool reuse_factor = false;           // cholesky: keep the factor while CG converges fast
  bool factor_valid = false;           // a factor of this matrix's pattern exists
  int last_iterations = 0;
  explicit Impl(const Layout& l) : layout(l) {}
};

LinearSolver::LinearSolver(const Layout& layout, const std::string& method,
                           const std::vector<double>& px, const std::vector<double>& py,
                           const std::vector<double>& pz, double rtol)
    : impl_(std::make_unique<Impl>(layout)), method_(method) {
  petsc_init();
  Impl& d = *impl_;
  d.symmetric = method == "cholesky";
  const PetscInt nloc = 6 * static_cast<PetscInt>(layout.row_end - layout.row_begin);
  FLEXDEM_PETSC(VecCreateMPI(PETSC_COMM_WORLD, nloc, PETSC_DETERMINE, &d.b));
  FLEXDEM_PETSC(VecSetBlockSize(d.b, 6));
  FLEXDEM_PETSC(VecDuplicate(d.b, &d.x));
  FLEXDEM_PETSC(VecScatterCreateToAll(d.x, &d.toall, &d.xall));
  FLEXDEM_PETSC(KSPCreate(PETSC_COMM_WORLD, &d.ksp));
  PC pc;
  FLEXDEM_PETSC(KSPGetPC(d.ksp, &pc));
  if (method == "cholesky") {
    // Conjugate gradients preconditioned by the Cholesky factor of a recent tangent: the first
    // solve is direct, later ones reuse the factor while it is close enough (LinearSolver::solve).
    FLEXDEM_PETSC(KSPSetType(d.ksp, KSPCG));
    FLEXDEM_PETSC(KSPSetNormType(d.ksp, KSP_NORM_UNPRECONDITIONED));
    FLEXDEM_PETSC(KSPSetTolerances(d.ksp, rtol, 0.0, PETSC_DEFAULT, 200));
    FLEXDEM_PETSC(PCSetType(pc, PCCHOLESKY));
    FLEXDEM_PETSC(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS));
    d.reuse_factor = true;
  } else if (method == "cg-gamg" || method == "cg-hypre") {
    FLEXDEM_PETSC(KSPSetType(d.ksp, KSPCG));
    FLEXDEM_PETSC(KSPSetNormType(d.ksp, KSP_NORM_UNPRECONDITIONED));
    FLEXDEM_PETSC(KSPSetTolerances(d.ksp, rtol, 0.0, PETSC_DEFAULT, 20000));
    if (method == "cg-gamg") {
      FLEXDEM_PETSC(PCSetType(pc, PCGAMG));
    } else {
      FLEXDEM_PETSC(PCSetType(pc, PCHYPRE));
      FLEXDEM_PETSC(PCHYPRESetType(pc, "boomeramg"));
    }
    // Near-null space: the six rigid-body modes, three translations and three rotations about
    // the centroid (u = e x (x - c), theta = e), orthonormalised.
    double c[3] = {0, 0, 0};
    const double nn = static_cast<double>(px.size());
    for (std::size_t a = 0; a < px.size(); ++a) c[0] += px[a] / nn, c[1] += py[a] / nn, c[2] += pz[a] / nn;
    Vec modes[6];
    for (int k = 0; k < 6; ++k) {
      FLEXDEM_PETSC(VecDuplicate(d.b, &modes[k]));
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
          e[3 + ax] = 1.0;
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
    FLEXDEM_PETSC(MatNullSpaceCreate(PETSC_COMM_WORLD, PETSC_FALSE, 6, modes, &d.near_null));
    for (auto& v : modes) FLEXDEM_PETSC(VecDestroy(&v));
  } else {
    throw std::logic_error("LinearSolver: unknown method " + method);
  }
  // PETSc options given by the user (test.petsc_options, or the command line of PETSc) override
  // the choices above.
  FLEXDEM_PETSC(KSPSetFromOptions(d.ksp));
}

LinearSolver::~LinearSolver() {
  Impl& d = *impl_;
  if (d.near_null) MatNullSpaceDestroy(&d.near_null);
  if (d.ksp) KSPDestroy(&d.ksp);
  if (d.A) MatDestroy(&d.A);
  if (d.toall) VecScatterDestroy(&d.toall);
  if (d.xall) VecDestroy(&d.xall);
  if (d.x) VecDestroy(&d.x);
  if (d.b) VecDestroy(&d.b);
}

void LinearSolver::assemble(const Evaluation& ev, const std::vector<double>& ground) {
  Impl& d = *impl_;
  const Layout& l = d.layout;
  const std::size_t nrow = l.row_end - l.row_begin;
  // The pattern: every pair's two ends, plus each particle's diagonal block.
  std::vector<std::uint64_t> pattern;
  pattern.reserve(ev.pairs.size());
  for (const PairBlock& p : ev.pairs) pattern.push_back((std::uint64_t{p.i} << 32) | p.j);
  if (!d.A || pattern != d.pattern) {
    if (d.A) FLEXDEM_PETSC(MatDestroy(&d.A));
    std::vector<std::vector<std::uint32_t>> cols(nrow);
    auto add = [&](std::uint32_t gr, std::uint32_t gc) {
      if (gr < l.row_begin || gr >= l.row_end) return;
      if (d.symmetric && gc < gr) return;
      cols[gr - l.row_begin].push_back(gc);
    };
    for (std::size_t r = 0; r < nrow; ++r) cols[r].push_back(l.row_begin + static_cast<std::uint32_t>(r));
    for (const PairBlock& p : ev.pairs) {
      const std::uint32_t gi = l.global[p.i], gj = l.global[p.j];
      add(gi, gj), add(gj, gi);
    }
    std::vector<PetscInt> dnnz(nrow), onnz(nrow);
    for (std::size_t r = 0; r < nrow; ++r) {
      auto& c = cols[r];
      std::sort(c.begin(), c.end());
      c.erase(std::unique(c.begin(), c.end()), c.end());
      PetscInt in = 0;
      for (std::uint32_t g : c) in += (g >= l.row_begin && g < l.row_end);
      dnnz[r] = in, onnz[r] = static_cast<PetscInt>(c.size()) - in;
    }
    const PetscInt nloc = 6 * static_cast<PetscInt>(nrow);
    FLEXDEM_PETSC(MatCreate(PETSC_COMM_WORLD, &d.A));
    FLEXDEM_PETSC(MatSetSizes(d.A, nloc, nloc, PETSC_DETERMINE, PETSC_DETERMINE));
    FLEXDEM_PETSC(MatSetBlockSize(d.A, 6));
    FLEXDEM_PETSC(MatSetType(d.A, d.symmetric ? MATSBAIJ : MATAIJ));
    // One call fits every type: the full-row counts for AIJ, the upper-triangle ones for SBAIJ.
    FLEXDEM_PETSC(MatXAIJSetPreallocation(d.A, 6, dnnz.data(), onnz.data(), dnnz.data(),
                                          onnz.data()));
    if (d.symmetric) FLEXDEM_PETSC(MatSetOption(d.A, MAT_IGNORE_LOWER_TRIANGULAR, PETSC_TRUE));
    FLEXDEM_PETSC(MatSetOption(d.A, MAT_SYMMETRIC, PETSC_TRUE));
    if (d.near_null) FLEXDEM_PETSC(MatSetNearNullSpace(d.A, d.near_null));
    d.pattern = std::move(pattern);
    d.factor_valid = false;
  } else {
    FLEXDEM_PETSC(MatZeroEntries(d.A));
  }
  // Values: each rank adds the block rows of the particles it owns.
  PetscScalar vals[6 * 12];
  for (const PairBlock& p : ev.pairs) {
    const PetscInt g[2] = {static_cast<PetscInt>(l.global[p.i]), static_cast<PetscInt>(l.global[p.j])};
    for (int side = 0; side < 2; ++side) {
      const std::uint32_t a = side == 0 ? p.i : p.j;
      if (!l.owned[a]) continue;
      for (int r = 0; r < 6; ++r)
        for (int c = 0; c < 12; ++c) vals[12 * r + c] = p.K[6 * side + r][c];
      const PetscInt row = g[side];
      if (d.symmetric) {
        // Only blocks on or above the diagonal; the diagonal block is stored whole.
        for (int other = 0; other < 2; ++other) {
          if (g[other] < row) continue;
          PetscScalar blk[36];
          for (int r = 0; r < 6; ++r)
            for (int c = 0; c < 6; ++c) blk[6 * r + c] = p.K[6 * side + r][6 * other + c];
          FLEXDEM_PETSC(MatSetValuesBlocked(d.A, 1, &row, 1, &g[other], blk, ADD_VALUES));
        }
      } else {
        FLEXDEM_PETSC(MatSetValuesBlocked(d.A, 1, &row, 2, g, vals, ADD_VALUES));
      }
    }
  }
  // Diagonal blocks: the supports' contacts and the ground stiffness.
  std::vector<double> diag(36 * nrow, 0.0);
  for (const SelfBlock& sb : ev.selves) {
    if (!l.owned[sb.i]) continue;
    double* blk = &diag[36 * (l.global[sb.i] - l.row_begin)];
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) blk[6 * r + c] += sb.K[r][c];
  }
  for (std::size_t r = 0; r < nrow; ++r) {
    const std::uint32_t a = l.local[r];
    double* blk = &diag[36 * r];
    for (int c = 0; c < 6; ++c) blk[7 * c] += ground[6 * std::size_t{a} + c];
    const PetscInt row = static_cast<PetscInt>(l.row_begin + r);
    FLEXDEM_PETSC(MatSetValuesBlocked(d.A, 1, &row, 1, &row, blk, ADD_VALUES));
  }
  FLEXDEM_PETSC(MatAssemblyBegin(d.A, MAT_FINAL_ASSEMBLY));
  FLEXDEM_PETSC(MatAssemblyEnd(d.A, MAT_FINAL_ASSEMBLY));
  // A new factor when there is none for this pattern, or when the last solve with the old one
  // took more than kRefactorIterations CG iterations (the tangent has moved away from it).
  const bool refactor = !d.reuse_factor || !d.factor_valid || d.last_iterations > kRefactorIterations;
  FLEXDEM_PETSC(KSPSetReusePreconditioner(d.ksp, refactor ? PETSC_FALSE : PETSC_TRUE));
  FLEXDEM_PETSC(KSPSetOperators(d.ksp, d.A, d.A));
  if (refactor) d.factor_valid = false;
}

void LinearSolver::set_rtol(double rtol) {
  PetscInt maxit;
  PetscReal r, a, dt;
  FLEXDEM_PETSC(KSPGetTolerances(impl_->ksp, &r, &a, &dt, &maxit));
  FLEXDEM_PETSC(KSPSetTolerances(impl_->ksp, rtol, a, dt, maxit));
}

LinearStats LinearSolver::solve(const std::vector<double>& rhs, std::vector<double>& dq) {
  Impl& d = *impl_;
  const Layout& l = d.layout;
  LinearStats st;
  {
    PetscScalar* v;
    FLEXDEM_PETSC(VecGetArray(d.b, &v));
    for (std::size_t r = 0; r < l.local.size(); ++r)
      for (int c = 0; c < 6; ++c) v[6 * r + c] = rhs[6 * std::size_t{l.local[r]} + c];
    FLEXDEM_PETSC(VecRestoreArray(d.b, &v));
  }
  auto t0 = std::chrono::steady_clock::now();
  FLEXDEM_PETSC(KSPSetUp(d.ksp));
  PC pc;
  FLEXDEM_PETSC(KSPGetPC(d.ksp, &pc));
  FLEXDEM_PETSC(PCSetUp(pc));
  st.refactored = !d.factor_valid;
  d.factor_valid = true;
  st.seconds_setup = seconds_since(t0);
  t0 = std::chrono::steady_clock::now();
  FLEXDEM_PETSC(KSPSolve(d.ksp, d.b, d.x));
  st.seconds_solve = seconds_since(t0);
  KSPConvergedReason reason;
  FLEXDEM_PETSC(KSPGetConvergedReason(d.ksp, &reason));
  PetscInt its = 0;
  FLEXDEM_PETSC(KSPGetIterationNumber(d.ksp, &its));
  st.iterations = static_cast<int>(std::max<PetscInt>(its, 1));
  d.last_iterations = st.iterations;
  if (reason < 0 && d.reuse_factor && !st.refactored) {
    // The old factor was too far off: factor this tangent and solve again.
    FLEXDEM_PETSC(KSPSetReusePreconditioner(d.ksp, PETSC_FALSE));
    FLEXDEM_PETSC(KSPSetOperators(d.ksp, d.A, d.A));
    d.factor_valid = false;
    const LinearStats again = solve(rhs, dq);
    LinearStats sum = again;
    sum.iterations += st.iterations;
    sum.seconds_setup += st.seconds_setup, sum.seconds_solve += st.seconds_solve;
    return sum;
  }
  if (reason < 0) {
    PetscReal rn = 0;
    KSPGetResidualNorm(d.ksp, &rn);
    throw NumericalError(fmt::format(
        "the linear solve ({}) failed: PETSc reason {} after {} iterations, residual norm {:.3g}{}",
        method_, static_cast<int>(reason), its, rn,
        reason == KSP_DIVERGED_PC_FAILED ? " (the factorisation or preconditioner failed: a "
                                           "singular tangent, e.g. a particle held by nothing)"
                                         : ""));
  }
  FLEXDEM_PETSC(VecScatterBegin(d.toall, d.x, d.xall, INSERT_VALUES, SCATTER_FORWARD));
  FLEXDEM_PETSC(VecScatterEnd(d.toall, d.x, d.xall, INSERT_VALUES, SCATTER_FORWARD));
  const PetscScalar* all;
  FLEXDEM_PETSC(VecGetArrayRead(d.xall, &all));
  dq.resize(6 * l.global.size());
  for (std::size_t a = 0; a < l.global.size(); ++a)
    for (int c = 0; c < 6; ++c) dq[6 * a + c] = all[6 * std::size_t{l.global[a]} + c];
  FLEXDEM_PETSC(VecRestoreArrayRead(d.xall, &all));
  return st;
}

}  // namespace flexdem::quasi_static
