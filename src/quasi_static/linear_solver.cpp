#include "quasi_static/linear_solver.hpp"

#include <petscksp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

#include <fmt/format.h>

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

#include "core/errors.hpp"

namespace flexdem::quasi_static {

namespace {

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

/// LU factors with partial pivoting of a small dense matrix (the Woodbury capacitance: one row
/// per support contact), row-major.
struct DenseLU {
  std::size_t m = 0;
  std::vector<double> a;           // [m m] L (unit, below) and U
  std::vector<std::size_t> piv;    // [m] row swapped into place at each column
  void factor(std::vector<double> mat, std::size_t size) {
    m = size, a = std::move(mat), piv.resize(m);
    for (std::size_t c = 0; c < m; ++c) {
      std::size_t p = c;
      for (std::size_t r = c + 1; r < m; ++r)
        if (std::fabs(a[r * m + c]) > std::fabs(a[p * m + c])) p = r;
      piv[c] = p;
      if (p != c)
        for (std::size_t k = 0; k < m; ++k) std::swap(a[c * m + k], a[p * m + k]);
      if (a[c * m + c] == 0.0)
        throw NumericalError("the support update of the factored tangent is singular");
      for (std::size_t r = c + 1; r < m; ++r) {
        const double f = a[r * m + c] /= a[c * m + c];
        for (std::size_t k = c + 1; k < m; ++k) a[r * m + k] -= f * a[c * m + k];
      }
    }
  }
  void solve(std::vector<double>& x) const {
    for (std::size_t c = 0; c < m; ++c) {
      std::swap(x[c], x[piv[c]]);
      for (std::size_t r = c + 1; r < m; ++r) x[r] -= a[r * m + c] * x[c];
    }
    for (std::size_t r = m; r-- > 0;) {
      for (std::size_t k = r + 1; k < m; ++k) x[r] -= a[r * m + k] * x[k];
      x[r] /= a[r * m + r];
    }
  }
};

/// Every rank's support springs (each rank evaluates those of the particles it owns), in the
/// order of (particle, support) on every rank.
std::vector<SupportSpring> all_springs(const std::vector<SupportSpring>& mine) {
  std::vector<SupportSpring> all;
  int size = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  if (size == 1) {
    all = mine;
  } else {
    constexpr int kDoubles = 6;  // i, body, k, n
    std::vector<double> send;
    for (const SupportSpring& sp : mine)
      send.insert(send.end(), {static_cast<double>(sp.i), static_cast<double>(sp.body), sp.k,
                               sp.n[0], sp.n[1], sp.n[2]});
    const int count = static_cast<int>(send.size());
    std::vector<int> counts(static_cast<std::size_t>(size)), offsets(static_cast<std::size_t>(size), 0);
    MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, PETSC_COMM_WORLD);
    for (std::size_t r = 1; r < counts.size(); ++r) offsets[r] = offsets[r - 1] + counts[r - 1];
    std::vector<double> recv(static_cast<std::size_t>(offsets.back() + counts.back()));
    MPI_Allgatherv(send.data(), count, MPI_DOUBLE, recv.data(), counts.data(), offsets.data(),
                   MPI_DOUBLE, PETSC_COMM_WORLD);
    for (std::size_t k = 0; k + kDoubles <= recv.size(); k += kDoubles)
      all.push_back(SupportSpring{static_cast<std::uint32_t>(recv[k]),
                                  static_cast<std::uint32_t>(recv[k + 1]), recv[k + 2],
                                  {recv[k + 3], recv[k + 4], recv[k + 5]}});
  }
  std::sort(all.begin(), all.end(), [](const SupportSpring& a, const SupportSpring& b) {
    return a.i != b.i ? a.i < b.i : a.body < b.body;
  });
  return all;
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
  bool factor_valid = false;           // F is the factor of the assembled matrix's pattern

  // The factored tangent with low-rank support updates (LinearSolver::factor).
  Mat F = nullptr;  // the factor K_f (owned by the preconditioner)
  struct Column {
    std::uint32_t i;        // particle
    double n[3];            // u_c: the contact's normal when first seen
    double k_ref;           // its stiffness in K_f (0: not touching then)
    std::vector<double> w;  // K_f^-1 u_c [6 n], replicated; empty until first needed
  };
  std::vector<Column> cols;
  std::unordered_map<std::uint64_t, std::size_t> col_of;  // (particle, body) -> column
  std::vector<std::size_t> active;                        // columns with d_c != 0
  std::vector<double> d;                                  // [active] d_c [N/m]
  DenseLU cap;                                            // I + D U^T W over the active columns
  std::map<int, std::vector<double>> kept;                // apply_kept: K_f^-1 rhs by key
  int substitutions = 0;

  explicit Impl(const Layout& l) : layout(l) {}

  /// out = K_f^-1 rhs ([6 n], replicated).
  void substitute(const std::vector<double>& rhs, std::vector<double>& out) {
    PetscScalar* v;
    FLEXDEM_PETSC(VecGetArray(b, &v));
    for (std::size_t r = 0; r < layout.local.size(); ++r)
      for (int c = 0; c < 6; ++c) v[6 * r + c] = rhs[6 * std::size_t{layout.local[r]} + c];
    FLEXDEM_PETSC(VecRestoreArray(b, &v));
    FLEXDEM_PETSC(MatSolve(F, b, x));
    ++substitutions;
    gather(out);
  }
  /// The distributed solution x, replicated in storage order.
  void gather(std::vector<double>& out) {
    FLEXDEM_PETSC(VecScatterBegin(toall, x, xall, INSERT_VALUES, SCATTER_FORWARD));
    FLEXDEM_PETSC(VecScatterEnd(toall, x, xall, INSERT_VALUES, SCATTER_FORWARD));
    const PetscScalar* all;
    FLEXDEM_PETSC(VecGetArrayRead(xall, &all));
    out.resize(6 * layout.global.size());
    for (std::size_t a = 0; a < layout.global.size(); ++a)
      for (int c = 0; c < 6; ++c) out[6 * a + c] = all[6 * std::size_t{layout.global[a]} + c];
    FLEXDEM_PETSC(VecRestoreArrayRead(xall, &all));
  }
  /// y <- y - W (I + D U^T W)^-1 D U^T y: from K_f^-1 rhs to P^-1 rhs.
  void correct(std::vector<double>& y) const {
    const std::size_t m = active.size();
    if (m == 0) return;
    std::vector<double> z(m);
    for (std::size_t r = 0; r < m; ++r) {
      const Column& c = cols[active[r]];
      const double* yi = &y[6 * std::size_t{c.i}];
      z[r] = d[r] * (c.n[0] * yi[0] + c.n[1] * yi[1] + c.n[2] * yi[2]);
    }
    cap.solve(z);
    for (std::size_t r = 0; r < m; ++r) {
      const std::vector<double>& w = cols[active[r]].w;
      const double zr = z[r];
      for (std::size_t k = 0; k < y.size(); ++k) y[k] -= zr * w[k];
    }
  }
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
    // The factor itself is what newton.cpp uses (factor, apply); solve() is then a direct solve
    // polished by conjugate gradients.
    FLEXDEM_PETSC(KSPSetType(d.ksp, KSPCG));
    FLEXDEM_PETSC(KSPSetNormType(d.ksp, KSP_NORM_UNPRECONDITIONED));
    FLEXDEM_PETSC(KSPSetTolerances(d.ksp, rtol, 0.0, PETSC_DEFAULT, 200));
    FLEXDEM_PETSC(PCSetType(pc, PCCHOLESKY));
    FLEXDEM_PETSC(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS));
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
  // The preconditioner (factor) of the next solve is made for this matrix.
  FLEXDEM_PETSC(KSPSetReusePreconditioner(d.ksp, PETSC_FALSE));
  FLEXDEM_PETSC(KSPSetOperators(d.ksp, d.A, d.A));
  d.factor_valid = false;
}

void LinearSolver::set_rtol(double rtol) {
  PetscInt maxit;
  PetscReal r, a, dt;
  FLEXDEM_PETSC(KSPGetTolerances(impl_->ksp, &r, &a, &dt, &maxit));
  FLEXDEM_PETSC(KSPSetTolerances(impl_->ksp, rtol, a, dt, maxit));
}

void LinearSolver::factor(const Evaluation& ev, const std::vector<double>& ground) {
  Impl& d = *impl_;
  if (method_ != "cholesky")
    throw std::logic_error("LinearSolver::factor: only the cholesky method keeps a factor");
  assemble(ev, ground);
  FLEXDEM_PETSC(KSPSetUp(d.ksp));
  PC pc;
  FLEXDEM_PETSC(KSPGetPC(d.ksp, &pc));
  FLEXDEM_PETSC(PCSetUp(pc));
  PCFailedReason why = PC_NOERROR;
  FLEXDEM_PETSC(PCGetFailedReason(pc, &why));
  if (why != PC_NOERROR)
    throw NumericalError(fmt::format(
        "the Cholesky factorisation of the tangent failed (PETSc reason {}): a singular tangent, "
        "e.g. a particle held by nothing",
        static_cast<int>(why)));
  FLEXDEM_PETSC(PCFactorGetMatrix(pc, &d.F));
  d.factor_valid = true;
  d.cols.clear();
  d.col_of.clear();
  d.kept.clear();
  d.active.clear();
  d.d.clear();
  for (const SupportSpring& sp : all_springs(ev.springs)) {
    const std::uint64_t key = (std::uint64_t{sp.i} << 32) | sp.body;
    d.col_of[key] = d.cols.size();
    d.cols.push_back(Impl::Column{sp.i, {sp.n[0], sp.n[1], sp.n[2]}, sp.k, {}});
  }
}

bool LinearSolver::has_factor() const { return impl_->F != nullptr && impl_->factor_valid; }

void LinearSolver::update_supports(const Evaluation& ev) {
  Impl& d = *impl_;
  std::vector<double> dc(d.cols.size());
  for (std::size_t c = 0; c < d.cols.size(); ++c) dc[c] = -d.cols[c].k_ref;
  for (const SupportSpring& sp : all_springs(ev.springs)) {
    const std::uint64_t key = (std::uint64_t{sp.i} << 32) | sp.body;
    auto it = d.col_of.find(key);
    if (it == d.col_of.end()) {
      it = d.col_of.emplace(key, d.cols.size()).first;
      d.cols.push_back(Impl::Column{sp.i, {sp.n[0], sp.n[1], sp.n[2]}, 0.0, {}});
      dc.push_back(0.0);
    }
    // The spring k n n^T seen along the column's normal u_c (they differ by the particle's turn
    // round the support since the contact was first seen: about 1e-4 rad).
    const Impl::Column& c = d.cols[it->second];
    const double cs = c.n[0] * sp.n[0] + c.n[1] * sp.n[1] + c.n[2] * sp.n[2];
    dc[it->second] += sp.k * cs * cs;
  }
  d.active.clear();
  d.d.clear();
  std::vector<double> e;
  for (std::size_t c = 0; c < d.cols.size(); ++c) {
    if (dc[c] == 0.0) continue;
    Impl::Column& col = d.cols[c];
    if (col.w.empty()) {
      e.assign(6 * d.layout.global.size(), 0.0);
      for (int k = 0; k < 3; ++k) e[6 * std::size_t{col.i} + k] = col.n[k];
      d.substitute(e, col.w);
    }
    d.active.push_back(c);
    d.d.push_back(dc[c]);
  }
  const std::size_t m = d.active.size();
  if (m == 0) return;
  std::vector<double> C(m * m, 0.0);
  for (std::size_t r = 0; r < m; ++r) {
    const Impl::Column& cr = d.cols[d.active[r]];
    C[r * m + r] = 1.0;
    for (std::size_t c = 0; c < m; ++c) {
      const double* w = &d.cols[d.active[c]].w[6 * std::size_t{cr.i}];
      C[r * m + c] += d.d[r] * (cr.n[0] * w[0] + cr.n[1] * w[1] + cr.n[2] * w[2]);
    }
  }
  d.cap.factor(std::move(C), m);
}

void LinearSolver::apply(const std::vector<double>& rhs, std::vector<double>& out) {
  impl_->substitute(rhs, out);
  impl_->correct(out);
}

void LinearSolver::apply_kept(int key, const std::vector<double>& rhs, std::vector<double>& out) {
  Impl& d = *impl_;
  auto it = d.kept.find(key);
  if (it == d.kept.end()) {
    it = d.kept.emplace(key, std::vector<double>{}).first;
    d.substitute(rhs, it->second);
  }
  out = it->second;
  d.correct(out);
}

int LinearSolver::substitutions() const { return impl_->substitutions; }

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
