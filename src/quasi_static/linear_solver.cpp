#include "quasi_static/linear_solver.hpp"

#include <petscksp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <unordered_map>
#include <utility>

#include <fmt/format.h>

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

#include "core/dense_lu.hpp"
#include "core/errors.hpp"
#include "core/parallel.hpp"
#include "quasi_static/dense_columns.hpp"
#include "quasi_static/threaded_operator.hpp"
#include "quasi_static/threaded_prolongator.hpp"

namespace flexdem::quasi_static {

namespace {

void check(PetscErrorCode rc, const char* what) {
  if (rc != 0) throw NumericalError(fmt::format("PETSc: {} failed with error code {}", what, rc));
}
#define FLEXDEM_PETSC(call) check((call), #call)

bool g_initialised = false;
// -log_view's line for CG's and the finest level's matrix-free product (Impl::pair_product).
PetscLogEvent g_pair_product_event = 0;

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

/// The tangent's diagonal blocks besides the pairs' own, in PETSc's units: the ground stiffness,
/// a diagonal on every row, and the supports' contacts, a 6 x 6 block on the few rows they
/// touch. 48 bytes a row where a dense block on every row took 288 (0.29 GB at 10^6 particles,
/// read at every product of CG's operator and the finest level's).
struct DiagonalBlocks {
  std::vector<double> ground;       // [6 rows]
  std::vector<std::uint32_t> rows;  // the rows with a support block, ascending
  std::vector<double> blocks;       // [36 per entry of rows]: support blocks, ground on their diagonal
  /// The block of row r if it has one, else nullptr (r's diagonal is then ground[6 r ..]).
  const double* block(std::size_t r) const {
    const auto it = std::lower_bound(rows.begin(), rows.end(), r);
    return it != rows.end() && *it == r ? &blocks[36 * static_cast<std::size_t>(it - rows.begin())] : nullptr;
  }
  double* block(std::size_t r) { return const_cast<double*>(std::as_const(*this).block(r)); }
};

/// The Woodbury capacitance I + D U^T W of a support update factored (one row per contact).
void factor_capacitance(DenseLU& lu, std::vector<double> C, std::size_t m) {
  if (!lu.factor(std::move(C), m))
    throw NumericalError("the support update of the tangent's inverse is singular");
}

/// C^T M^-1 C of the constrained preconditioner factored.
void factor_gram(DenseLU& lu, std::vector<double> G, std::size_t m) {
  if (!lu.factor(std::move(G), m))
    throw NumericalError("the constrained preconditioner's C^T M^-1 C is singular");
}

/// Every rank's support springs (each rank evaluates those of the particles it owns) with their
/// particle as its global block row (SupportSpring::i), in the same order on every rank: on one
/// process the evaluation's own (particle, support) order, with MPI that of (row, support). (The
/// order sets that of the support update's columns, hence the bits; one process keeps those it
/// always had.) A row names a particle on every rank, where a storage index names one only on a
/// rank that holds it (a distributed run's slab, quasi_static/slab.hpp).
std::vector<SupportSpring> all_springs(const std::vector<SupportSpring>& mine, const Layout& layout) {
  std::vector<SupportSpring> all;
  int size = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  if (size == 1) {
    all = mine;
    for (SupportSpring& sp : all) sp.i = layout.global[sp.i];
    return all;
  } else {
    constexpr int kDoubles = 6;  // row, body, k, n
    std::vector<double> send;
    for (const SupportSpring& sp : mine)
      send.insert(send.end(), {static_cast<double>(layout.global[sp.i]), static_cast<double>(sp.body), sp.k,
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


/// The support update's d_c for every column (the factor's or a kept multigrid hierarchy's):
/// the stiffness of the springs seen along the column's normal u_c now, less the column's
/// stiffness in the matrix it updates (k_ref). A spring without a column gets one (k_ref 0,
/// made by `make`). The spring and u_c differ by the particle's turn round the support since
/// the contact was first seen: about 1e-4 rad.
template <class Column, class Make>
std::vector<double> support_changes(std::vector<Column>& cols,
                                    std::unordered_map<std::uint64_t, std::size_t>& col_of,
                                    const std::vector<SupportSpring>& springs, Make make) {
  std::vector<double> dc(cols.size());
  for (std::size_t c = 0; c < cols.size(); ++c) dc[c] = -cols[c].k_ref;
  for (const SupportSpring& sp : springs) {
    const std::uint64_t key = (std::uint64_t{sp.i} << 32) | sp.body;
    auto it = col_of.find(key);
    if (it == col_of.end()) {
      it = col_of.emplace(key, cols.size()).first;
      cols.push_back(make(sp));
      dc.push_back(0.0);
    }
    const Column& c = cols[it->second];
    // The same normal as the column's gives cs = 1 exactly: its dot product with itself can
    // round to 1 - 1e-16, and the d_c of 1e-16 k that made asked for M^-1 u_c (a V-cycle, about
    // 0.7 s at 10^6 particles) for every contact at the first solve after a set-up.
    const bool same = c.n[0] == sp.n[0] && c.n[1] == sp.n[1] && c.n[2] == sp.n[2];
    const double cs = same ? 1.0 : c.n[0] * sp.n[0] + c.n[1] * sp.n[1] + c.n[2] * sp.n[2];
    dc[it->second] += sp.k * cs * cs;
  }
  return dc;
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
    FLEXDEM_PETSC(PetscLogEventRegister("FlexPairProduct", MAT_CLASSID, &g_pair_product_event));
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

Layout slab_layout(const std::vector<double>& x) { return slab_layout(x, mpi_rank(), mpi_size()); }

Layout slab_layout(const std::vector<double>& x, int rank, int ranks) {
  const std::size_t n = x.size();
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
    std::uint32_t i;        // particle (global block row)
    double n[3];            // u_c: the contact's normal when first seen
    double k_ref;           // its stiffness in K_f (0: not touching then)
    std::vector<double> w;  // K_f^-1 u_c [6 n], every particle; empty until first needed
  };
  std::vector<Column> cols;
  std::unordered_map<std::uint64_t, std::size_t> col_of;  // (particle, body) -> column
  std::vector<std::size_t> active;                        // columns with d_c != 0
  std::vector<double> d;                                  // [active] d_c [N/m]
  DenseLU cap;                                            // I + D U^T W over the active columns
  std::map<int, std::vector<double>> kept;                // apply_kept: K_f^-1 rhs by key
  int substitutions = 0;

  double scale[6] = {1, 1, 1, 1, 1, 1};  // S: the unknowns PETSc sees are q_c / scale[c]

  // Iterative methods: the KSP's preconditioner is a shell around the multigrid one (`inner`)
  // that keeps every preconditioned residual on the constraints' complement (set_constraints).
  PC inner = nullptr;
  std::vector<Vec> cvec;     // the constraints' columns S c, orthonormal, in PETSc's unknowns
  std::vector<Vec> zvec;     // M^-1 cvec for the current set-up of `inner`
  DenseLU gram;              // C^T M^-1 C
  Vec work = nullptr;        // r - C lambda
  bool rebuild_pc = true;    // the next solve sets the preconditioner up afresh
  std::vector<Vec> zbase;    // M^-1 cvec of the set-up (zvec is that of the support update)
  std::vector<std::vector<double>> c_raw;  // the columns as set_constraints last got them
  // The support update of a kept hierarchy, as that of the factor (LinearSolver::factor): the
  // preconditioner is that of M + sum_c u_c d_c u_c^T, with M the set-up's multigrid operator,
  // u_c a touching support contact's normal on its particle's translations and d_c its
  // stiffness now less at the set-up, by the Woodbury identity with W = M^-1 U.
  struct MgSpring {
    std::uint32_t i;    // particle (global block row)
    double n[3];        // the contact's normal when first seen
    double k_ref;       // its stiffness in P (0: not touching at the set-up)
    std::ptrdiff_t w = -1;  // its column of wcols, M^-1 u_c, made when first needed
  };
  DenseColumns wcols;  // the columns of W over this rank's unknowns
  Vec col_u = nullptr, col_w = nullptr;  // a column's u and its M^-1 u (mg_update)
  std::vector<MgSpring> mg;
  std::unordered_map<std::uint64_t, std::size_t> mg_of;  // (particle, body) -> column
  std::vector<std::size_t> mg_active;                    // columns with d_c != 0
  std::vector<double> mg_d;                              // [active] d_c [N/m]
  DenseLU mg_cap;                                        // I + D U^T W
  std::vector<SupportSpring> springs_now;                // every rank's, at the last assemble
  Mat P = nullptr;  // the multigrid set-up's matrix (AIJ): the tangent at the last set-up
  int its_fresh = 0;         // Krylov iterations of the first solve after a set-up

  std::string method;  // cg-gamg or cg-hypre: the preconditioner renew_P makes anew
  int threaded_levels = 0;  // prolongators of the last set-up applied on the thread team
  int threaded_operators = 0;  // coarse-level operators of the last set-up on the thread team
  // [rows] the storage index of each global block row, where this rank holds every particle
  // (the factor's support update reads its columns at any contact's particle); else empty.
  std::vector<std::uint32_t> row_local;
  explicit Impl(const Layout& l) : layout(l) {
    if (l.global.size() == l.rank_begin.back()) {
      row_local.resize(l.global.size());
      for (std::size_t a = 0; a < l.global.size(); ++a) row_local[l.global[a]] = static_cast<std::uint32_t>(a);
    }
  }
  bool owns_row(std::uint32_t g) const { return g >= layout.row_begin && g < layout.row_end; }
  /// The storage index of global row g (a layout of every particle only).
  std::size_t local_of(std::uint32_t g) const {
    if (row_local.empty())
      throw std::logic_error("LinearSolver: the factor's support update needs every particle on each rank");
    return row_local[g];
  }

  /// u_c^T v for a vector in PETSc's unknowns (the translations are not scaled), over the ranks.
  void mg_dots(const std::vector<std::size_t>& which, Vec v, std::vector<double>& out) const {
    const PetscScalar* a;
    FLEXDEM_PETSC(VecGetArrayRead(v, &a));
    mg_dots(which, [a](std::size_t row) { return a[row]; }, out);
    FLEXDEM_PETSC(VecRestoreArrayRead(v, &a));
  }
  /// The same for the local rows `at(row)` of a vector (a column of W).
  template <class At>
  void mg_dots(const std::vector<std::size_t>& which, At at, std::vector<double>& out) const {
    out.assign(which.size(), 0.0);
    for (std::size_t r = 0; r < which.size(); ++r) {
      const MgSpring& c = mg[which[r]];
      if (!owns_row(c.i)) continue;
      const std::size_t t = 6 * std::size_t{c.i - layout.row_begin};
      out[r] = c.n[0] * at(t) + c.n[1] * at(t + 1) + c.n[2] * at(t + 2);
    }
    if (!out.empty())
      MPI_Allreduce(MPI_IN_PLACE, out.data(), static_cast<int>(out.size()), MPI_DOUBLE, MPI_SUM,
                    PETSC_COMM_WORLD);
  }
  /// y <- y - W (I + D U^T W)^-1 D U^T y: from M^-1 v to the updated preconditioner's.
  void mg_correct(Vec y) const {
    const std::size_t m = mg_active.size();
    if (m == 0) return;
    std::vector<double> g;
    mg_dots(mg_active, y, g);
    for (std::size_t r = 0; r < m; ++r) g[r] *= -mg_d[r];
    mg_cap.solve(g);
    std::vector<double> gc(wcols.columns(), 0.0);
    for (std::size_t r = 0; r < m; ++r) gc[static_cast<std::size_t>(mg[mg_active[r]].w)] = g[r];
    PetscScalar* a;
    FLEXDEM_PETSC(VecGetArray(y, &a));
    wcols.add_product(gc, a);
    FLEXDEM_PETSC(VecRestoreArray(y, &a));
  }
  void mg_clear() {
    wcols.clear();
    mg.clear(), mg_of.clear(), mg_active.clear(), mg_d.clear();
  }
  /// At a set-up: the touching contacts' stiffness is in P.
  void mg_reset() {
    mg_clear();
    for (const SupportSpring& sp : springs_now) {
      if (sp.k <= 0) continue;
      mg_of[(std::uint64_t{sp.i} << 32) | sp.body] = mg.size();
      mg.push_back(MgSpring{sp.i, {sp.n[0], sp.n[1], sp.n[2]}, sp.k, -1});
    }
  }
  /// Before a solve with a kept hierarchy: d_c from the last assemble's contacts, their columns
  /// of W, the capacitance matrix, and Z and C^T Z of the updated preconditioner.
  void mg_update() {
    const std::vector<double> dc = support_changes(mg, mg_of, springs_now, [](const SupportSpring& sp) {
      return MgSpring{sp.i, {sp.n[0], sp.n[1], sp.n[2]}, 0.0, -1};
    });
    mg_active.clear(), mg_d.clear();
    const auto t0 = std::chrono::steady_clock::now();
    std::size_t made = 0;
    for (std::size_t c = 0; c < mg.size(); ++c) {
      if (dc[c] == 0.0) continue;
      MgSpring& col = mg[c];
      if (col.w < 0) {
        ++made;
        PetscInt nloc = 0;
        FLEXDEM_PETSC(VecGetLocalSize(b, &nloc));
        if (wcols.columns() == 0) wcols = DenseColumns(static_cast<std::size_t>(nloc));
        // u and w kept from column to column: two new vectors per column were 96 MB of fresh
        // pages each at 10^6 particles, and on this VM a first touch costs about 2.6 s per GB.
        if (!col_u) FLEXDEM_PETSC(VecDuplicate(b, &col_u));
        if (!col_w) FLEXDEM_PETSC(VecDuplicate(b, &col_w));
        FLEXDEM_PETSC(VecSet(col_u, 0.0));
        if (owns_row(col.i)) {
          PetscScalar* a;
          FLEXDEM_PETSC(VecGetArray(col_u, &a));
          for (int k = 0; k < 3; ++k) a[6 * (col.i - layout.row_begin) + k] = col.n[k];
          FLEXDEM_PETSC(VecRestoreArray(col_u, &a));
        }
        FLEXDEM_PETSC(PCApply(inner, col_u, col_w));
        const PetscScalar* wa;
        FLEXDEM_PETSC(VecGetArrayRead(col_w, &wa));
        col.w = static_cast<std::ptrdiff_t>(wcols.add(wa));
        FLEXDEM_PETSC(VecRestoreArrayRead(col_w, &wa));
      }
      mg_active.push_back(c);
      mg_d.push_back(dc[c]);
    }
    if (made > 0 && std::getenv("FLEXDEM_NEWTON_DEBUG"))
      fmt::print(stderr, "linear solver: support update: {} new columns of W in {:.3f} s, {} in use\n",
                 made, seconds_since(t0), mg_active.size());
    const std::size_t m = mg_active.size();
    if (m > 0) {
      std::vector<double> C(m * m, 0.0), col;
      for (std::size_t c = 0; c < m; ++c) {
        const auto w = static_cast<std::size_t>(mg[mg_active[c]].w);
        mg_dots(mg_active, [&](std::size_t row) { return wcols.at(w, row); }, col);
        for (std::size_t r = 0; r < m; ++r) C[r * m + c] = (r == c ? 1.0 : 0.0) + mg_d[r] * col[r];
      }
      factor_capacitance(mg_cap, std::move(C), m);
    }
    // Z = (updated M)^-1 C and its Gram matrix C^T Z.
    const std::size_t k = cvec.size();
    if (k == 0) return;
    std::vector<double> G(k * k);
    for (std::size_t j = 0; j < k; ++j) {
      FLEXDEM_PETSC(VecCopy(zbase[j], zvec[j]));
      mg_correct(zvec[j]);
    }
    for (std::size_t r = 0; r < k; ++r)
      for (std::size_t c = 0; c < k; ++c) {
        PetscScalar v;
        FLEXDEM_PETSC(VecDot(cvec[r], zvec[c], &v));
        G[r * k + c] = v;
      }
    factor_gram(gram, std::move(G), k);
  }

  // P's block rows, grouped for one insertion per row (AIJ inserts a block at a time about
  // four times slower than a whole sorted row: 0.15 s against 0.04 s per fill on the reference
  // specimen). For this rank's row r: its block columns prow_cols[prow[r] .. prow[r + 1]),
  // sorted, the diagonal included; for the k-th of them, the pair blocks that add into it,
  // pref[pref_start[k] .. pref_start[k + 1]), in pair order, each as pair << 2 | side << 1 |
  // other (the block K[6 side.., 6 other..] of the pair). Made for each fill and freed after
  // it, so that it is not held while the hierarchy is set up (0.5 KiB per particle).
  std::vector<std::uint32_t> prow, pref_start, pref;
  std::vector<PetscInt> prow_cols;

  void index_P_rows(const std::vector<PairTangent>& pairs) {
    const std::size_t nrow = layout.row_end - layout.row_begin;
    if (4 * pairs.size() >= (std::size_t{1} << 32))
      throw std::length_error("LinearSolver: more than 2^30 pairs on one rank");
    struct Entry {
      std::uint32_t row, col, ref;  // this rank's row, global column, packed block
    };
    std::vector<Entry> e;
    e.reserve(4 * pairs.size());
    for (std::uint32_t k = 0; k < pairs.size(); ++k) {
      const PairTangent& p = pairs[k];
      const std::uint32_t g[2] = {layout.global[p.i], layout.global[p.j]};
      for (std::uint32_t side = 0; side < 2; ++side) {
        if (!layout.owned[side == 0 ? p.i : p.j]) continue;
        for (std::uint32_t other = 0; other < 2; ++other)
          e.push_back(Entry{g[side] - layout.row_begin, g[other], k << 2 | side << 1 | other});
      }
    }
    std::sort(e.begin(), e.end(), [](const Entry& u, const Entry& w) {
      return u.row != w.row ? u.row < w.row : u.col != w.col ? u.col < w.col : u.ref < w.ref;
    });
    prow.assign(nrow + 1, 0);
    prow_cols.clear(), pref_start.clear(), pref.clear();
    std::size_t next = 0;
    for (std::uint32_t r = 0; r < nrow; ++r) {
      const std::uint32_t row = layout.row_begin + r;
      prow[r] = static_cast<std::uint32_t>(prow_cols.size());
      bool diag_seen = false;
      auto open_col = [&](std::uint32_t col) {
        prow_cols.push_back(static_cast<PetscInt>(col));
        pref_start.push_back(static_cast<std::uint32_t>(pref.size()));
      };
      for (; next < e.size() && e[next].row == r; ++next) {
        const std::uint32_t col = e[next].col;
        if (!diag_seen && col > row) open_col(row), diag_seen = true;
        if (prow_cols.size() == prow[r] || prow_cols.back() != static_cast<PetscInt>(col))
          open_col(col);
        if (col == row) diag_seen = true;
        pref.push_back(e[next].ref);
      }
      if (!diag_seen) open_col(row);  // a particle without pairs: its ground stiffness only
    }
    prow[nrow] = static_cast<std::uint32_t>(prow_cols.size());
    pref_start.push_back(static_cast<std::uint32_t>(pref.size()));
  }
  void free_P_index() {
    std::vector<std::uint32_t>().swap(prow);
    std::vector<std::uint32_t>().swap(pref_start);
    std::vector<std::uint32_t>().swap(pref);
    std::vector<PetscInt>().swap(prow_cols);
  }

  /// P's values from the pairs (in the order index_P_rows saw them) and this rank's diagonal
  /// blocks, in PETSc's units. The values of kRows block rows at a time are made on the thread
  /// team (each row's sums in the same order on any number of threads), then inserted row by
  /// row. Most of this phase is PETSc's insertion: at 10^6 particles it took 16.3 s, 10.8 s with
  /// MAT_SORTED_FULL (create_P) and the team, 5.7 s with huge pages too; the team alone gained
  /// little (10^5: 0.99 s against 1.02 s).
  void fill_P_rows(const std::vector<PairTangent>& pairs, const DiagonalBlocks& diag) {
    constexpr std::size_t kRows = 4096, kTask = 256;
    const std::size_t nrow = prow.size() - 1;
    std::vector<PetscScalar> vals;
    std::vector<std::size_t> at(kRows + 1);  // row r0 + i's values: vals[at[i] .. at[i + 1])
    for (std::size_t r0 = 0; r0 < nrow; r0 += kRows) {
      const std::size_t r1 = std::min(nrow, r0 + kRows);
      at[0] = 0;
      for (std::size_t r = r0; r < r1; ++r) at[r - r0 + 1] = at[r - r0] + 36 * (prow[r + 1] - prow[r]);
      vals.resize(at[r1 - r0]);
      parallel::for_each_block((r1 - r0 + kTask - 1) / kTask, [&](std::size_t t) {
        for (std::size_t r = r0 + t * kTask; r < std::min(r1, r0 + (t + 1) * kTask); ++r)
          make_P_row(pairs, diag, r, vals.data() + at[r - r0]);
      });
      for (std::size_t r = r0; r < r1; ++r) {
        const PetscInt row = static_cast<PetscInt>(layout.row_begin + r);
        FLEXDEM_PETSC(MatSetValuesBlocked(P, 1, &row, static_cast<PetscInt>(prow[r + 1] - prow[r]),
                                          &prow_cols[prow[r]], vals.data() + at[r - r0], INSERT_VALUES));
      }
    }
  }
  /// Block row r of P into vals [6 rows of 6 nc values, nc: its block columns].
  void make_P_row(const std::vector<PairTangent>& pairs, const DiagonalBlocks& diag,
                  std::size_t r, PetscScalar* vals) const {
    const PetscInt row = static_cast<PetscInt>(layout.row_begin + r);
    const std::size_t nc = prow[r + 1] - prow[r];
    const std::size_t ld = 6 * nc;  // row-major: 6 rows of 6 nc values
    std::fill(vals, vals + 36 * nc, 0.0);
    for (std::size_t c = 0; c < nc; ++c) {
      const std::size_t k = prow[r] + c;
      PetscScalar* v = vals + 6 * c;
      for (std::size_t q = pref_start[k]; q < pref_start[k + 1]; ++q) {
        const std::uint32_t ref = pref[q];
        double K[6][6];
        pairs[ref >> 2].part((ref >> 1) & 1, ref & 1, K);
        for (int i = 0; i < 6; ++i)
          for (int j = 0; j < 6; ++j) v[ld * i + j] += scale[i] * K[i][j] * scale[j];
      }
      if (prow_cols[k] == row) {
        if (const double* D = diag.block(r))
          for (int i = 0; i < 6; ++i)
            for (int j = 0; j < 6; ++j) v[ld * i + j] += D[6 * i + j];
        else
          for (int i = 0; i < 6; ++i) v[ld * i + i] += diag.ground[6 * r + i];
      }
    }
  }

  /// The last assemble's pair tangents and diagonal blocks (iterative methods), about 0.8 KiB
  /// per particle: CG's operator (tangent_product), and what P is filled from at a set-up, the
  /// retry's inside a solve included (converting an SBAIJ matrix into a new AIJ one took its own
  /// 5.4 KiB per particle at that moment, and PETSc 3.18's conversion into the existing P,
  /// MAT_REUSE_MATRIX, gave a wrong matrix: |A x - P x| = 1.1 |A x| on the reference specimen).
  // Shared with pairs_setup / diag_setup: at a set-up both name the same arrays, and the set-up's
  // stay alive on their own only once the next assemble replaces these.
  std::shared_ptr<const std::vector<PairTangent>> pairs_now;
  std::shared_ptr<const DiagonalBlocks> diag_now;
  /// y = S K S x from the pair points and diagonal blocks of the last assemble (in PETSc's
  /// unknowns: u and theta / scale[3]): for each pair the springs' response to the relative
  /// motion of its point (laws/pair_stiffness.hpp), K q = B^T K_u B q + C^T K_theta C q, added
  /// into the rows this rank owns. Each row's sum runs over its pairs in their fixed order, so
  /// it has the same bits on any number of ranks.
  void tangent_product(Vec xv, Vec yv) {
    if (!pairs_now || !diag_now)
      throw std::logic_error("LinearSolver: no tangent since release_operator(): assemble first");
    pair_product(*pairs_now, *diag_now, *slots_now, xv, yv);
  }
  /// The same product with the tangent of the last set-up of the hierarchy (its finest level).
  void setup_product(Vec xv, Vec yv) {
    pair_product(*pairs_setup, *diag_setup, *slots_setup, xv, yv);
  }
  // Where the product reads each pair's two ends, for one pattern of pairs (make_slots): slot s
  // of the local array x_l = [this rank's rows | its ghost rows], 6 unknowns each; s < rows: an
  // owned row. With several ranks x_l is gathered from x by one scatter of the owned and ghost
  // rows. The current tangent's and the set-up's are the same object while their patterns are
  // the same; a new pattern (a contact candidate that appears) gets its own, and the set-up
  // keeps its pattern's until the next set-up.
  struct Slots {
    std::vector<std::uint32_t> slot;         // [2 pairs]
    std::vector<std::uint32_t> block_start;  // [blocks + 1] into block_pairs (make_row_blocks)
    std::vector<std::uint32_t> block_pairs;  // the pairs of each block, in the pairs' order
    std::size_t rows_per_block = 1;          // block b: rows [b, b + 1) * rows_per_block
    Vec xg = nullptr;
    VecScatter toghost = nullptr;
    Slots() = default;
    Slots(const Slots&) = delete;
    Slots& operator=(const Slots&) = delete;
    ~Slots() {
      if (toghost) VecScatterDestroy(&toghost);
      if (xg) VecDestroy(&xg);
    }
  };
  std::shared_ptr<const Slots> slots_now, slots_setup;

  std::shared_ptr<const Slots> make_slots(const std::vector<PairTangent>& pairs) const {
    auto out = std::make_shared<Slots>();
    std::vector<std::uint32_t>& pair_slots = out->slot;
    const std::uint32_t rb = layout.row_begin, re = layout.row_end;
    constexpr std::uint32_t none = ~std::uint32_t{0};
    std::vector<std::uint32_t> ghost_of(layout.rank_begin.back(), none);  // by global row
    std::vector<PetscInt> rows;  // owned block rows, then the ghosts in order of first use
    for (std::uint32_t r = rb; r < re; ++r) rows.push_back(static_cast<PetscInt>(r));
    pair_slots.resize(2 * pairs.size());
    for (std::size_t k = 0; k < pairs.size(); ++k)
      for (int end = 0; end < 2; ++end) {
        const std::uint32_t g = layout.global[end == 0 ? pairs[k].i : pairs[k].j];
        std::uint32_t slot = g - rb;
        if (g < rb || g >= re) {
          if (ghost_of[g] == none) {
            ghost_of[g] = static_cast<std::uint32_t>(rows.size());
            rows.push_back(static_cast<PetscInt>(g));
          }
          slot = ghost_of[g];
        }
        pair_slots[2 * k + end] = slot;
      }
    make_row_blocks(re - rb, *out);
    if (mpi_size() == 1) return out;
    IS is;
    FLEXDEM_PETSC(VecCreateSeq(PETSC_COMM_SELF, 6 * static_cast<PetscInt>(rows.size()), &out->xg));
    FLEXDEM_PETSC(ISCreateBlock(PETSC_COMM_SELF, 6, static_cast<PetscInt>(rows.size()),
                                rows.data(), PETSC_COPY_VALUES, &is));
    FLEXDEM_PETSC(VecScatterCreate(x, is, out->xg, nullptr, &out->toghost));
    FLEXDEM_PETSC(ISDestroy(&is));
    return out;
  }

  // The product over the thread team (core/parallel.hpp): the owned rows are cut into blocks of
  // consecutive rows, and a block adds into its own rows the responses of every pair with an
  // end in them, in the pairs' order. A row then gets the same terms in the same order as in
  // one pass over all pairs, whatever the blocks, so y has the same bits for any number of
  // threads. A pair with its two ends in two blocks is evaluated in both: rows are ordered along
  // x, so these are the pairs across a block's faces, about (mean |dx| of a pair) / (the block's
  // length) of its pairs. Hence few blocks, four per thread for the balance, and no fewer than
  // kMinRowsPerBlock rows each (FLEXDEM_NEWTON_DEBUG prints the share): 2,048 rows of the 10^6
  // bench beam are 38 um of its length, about a diameter.
  static constexpr std::size_t kMinRowsPerBlock = 2048;
  static constexpr std::size_t kPrefetch = 16;  // pairs ahead (pair_product)
  static constexpr std::size_t kPrefetchRows = 400000;  // rows from which it prefetches

  static void make_row_blocks(std::size_t nrow, Slots& sl) {
    const std::vector<std::uint32_t>& pair_slots = sl.slot;
    std::vector<std::uint32_t>& block_start = sl.block_start;
    std::vector<std::uint32_t>& block_pairs = sl.block_pairs;
    const std::size_t nb = std::clamp<std::size_t>(
        nrow / kMinRowsPerBlock, 1, 4 * static_cast<std::size_t>(parallel::threads()));
    sl.rows_per_block = (nrow + nb - 1) / std::max<std::size_t>(nb, 1);
    const std::size_t np = pair_slots.size() / 2;
    block_start.assign(nb + 1, 0);
    auto blocks_of = [&](std::size_t k, std::uint32_t (&blks)[2]) {
      int m = 0;
      for (int end = 0; end < 2; ++end) {
        const std::uint32_t s = pair_slots[2 * k + end];
        if (s >= nrow) continue;  // a ghost row: another rank's
        const std::uint32_t blk = static_cast<std::uint32_t>(s / sl.rows_per_block);
        if (m == 0 || blks[0] != blk) blks[m++] = blk;
      }
      return m;
    };
    for (std::size_t k = 0; k < np; ++k) {
      std::uint32_t bk[2];
      const int m = blocks_of(k, bk);
      for (int e = 0; e < m; ++e) ++block_start[bk[e] + 1];
    }
    for (std::size_t q = 0; q < nb; ++q) block_start[q + 1] += block_start[q];
    block_pairs.assign(block_start[nb], 0);
    std::vector<std::uint32_t> fill(block_start.begin(), block_start.end() - 1);
    for (std::size_t k = 0; k < np; ++k) {
      std::uint32_t bk[2];
      const int m = blocks_of(k, bk);
      for (int e = 0; e < m; ++e) block_pairs[fill[bk[e]]++] = static_cast<std::uint32_t>(k);
    }
    if (std::getenv("FLEXDEM_NEWTON_DEBUG"))
      fmt::print(stderr, "linear solver: product in {} blocks of {} rows, {:.1f} % of the pairs in two\n",
                 nb, sl.rows_per_block,
                 np ? 100.0 * static_cast<double>(block_pairs.size() - np) / static_cast<double>(np) : 0.0);
  }

  void pair_product(const std::vector<PairTangent>& pairs, const DiagonalBlocks& diag,
                    const Slots& sl, Vec xv, Vec yv) {
    const std::vector<std::uint32_t>& pair_slots = sl.slot;
    const std::vector<std::uint32_t>& block_start = sl.block_start;
    const std::vector<std::uint32_t>& block_pairs = sl.block_pairs;
    Vec xg = sl.xg;
    if (2 * pairs.size() != pair_slots.size())
      throw std::logic_error("LinearSolver: the pair points are not of the matrix's pattern");
    FLEXDEM_PETSC(PetscLogEventBegin(g_pair_product_event, 0, 0, 0, 0));
    const bool many = mpi_size() > 1;
    const PetscScalar* xl;  // x_l: the owned rows, then the ghosts
    if (many) {
      FLEXDEM_PETSC(VecScatterBegin(sl.toghost, xv, xg, INSERT_VALUES, SCATTER_FORWARD));
      FLEXDEM_PETSC(VecScatterEnd(sl.toghost, xv, xg, INSERT_VALUES, SCATTER_FORWARD));
      FLEXDEM_PETSC(VecGetArrayRead(xg, &xl));
    } else {
      FLEXDEM_PETSC(VecGetArrayRead(xv, &xl));
    }
    PetscScalar* y;
    FLEXDEM_PETSC(VecGetArray(yv, &y));
    const std::size_t nrow = layout.row_end - layout.row_begin;
    const double sr = scale[3];  // theta = sr * (the unknown), moment rows times sr
    const std::size_t nb = block_start.size() - 1;
    // Where x and y (48 bytes a row each) outgrow the caches: on the 10^5 beam (4.8 MB each)
    // the prefetches cost 12 % of the product's time, on the 10^6 beam they save (below).
    const bool prefetch = nrow >= kPrefetchRows;
    parallel::for_each_block(nb, [&](std::size_t blk) {
      const std::size_t r0 = blk * sl.rows_per_block, r1 = std::min(nrow, r0 + sl.rows_per_block);
      for (std::size_t r = r0; r < r1; ++r) {
        const std::size_t e = 6 * r;
        for (int a = 0; a < 6; ++a) y[e + a] = diag.ground[e + a] * xl[e + a];
      }
      // The support blocks whole (the ground on their diagonal): the same sum as a dense row.
      for (auto it = std::lower_bound(diag.rows.begin(), diag.rows.end(), r0);
           it != diag.rows.end() && *it < r1; ++it) {
        const double* D = &diag.blocks[36 * static_cast<std::size_t>(it - diag.rows.begin())];
        const PetscScalar* xr = xl + 6 * std::size_t{*it};
        for (int a = 0; a < 6; ++a) {
          double v = 0;
          for (int c = 0; c < 6; ++c) v += D[6 * a + c] * xr[c];
          y[6 * std::size_t{*it} + a] = v;
        }
      }
      const std::size_t q_end = block_start[blk + 1];
      for (std::size_t q = block_start[blk]; q < q_end; ++q) {
        // The pair kPrefetch ahead and its second end's rows asked for now: at 10^6 particles
        // that end lies 888 rows from the first on average (at most 4,096), beyond the caches,
        // and without it the loop waited on those reads (0.110 s a product there, 0.074 s with).
        if (prefetch && q + kPrefetch < q_end) {
          const std::size_t kp = block_pairs[q + kPrefetch];
          __builtin_prefetch(&pairs[kp].point);
          const std::size_t sp = std::size_t{pair_slots[2 * kp + 1]};
          __builtin_prefetch(xl + 6 * sp);
          __builtin_prefetch(y + 6 * sp, 1);
        }
        const std::size_t k = block_pairs[q];
        const std::uint32_t si = pair_slots[2 * k], sj = pair_slots[2 * k + 1];
        const bool own_i = si >= r0 && si < r1, own_j = sj >= r0 && sj < r1;
        const PetscScalar* qi = xl + 6 * std::size_t{si};
        const PetscScalar* qj = xl + 6 * std::size_t{sj};
        const laws::PairPoint& t = pairs[k].point;
        const double* n = t.n;
        // With theta = sr q_rot: du = u_j - u_i + l_i n x theta_i + l_j n x theta_j
        // = u_j - u_i + n x s, s = li q_rot,i + lj q_rot,j (li = sr l_i); dtheta = theta_j - theta_i.
        // (The cross product taken once for both arms: 100 operations a pair instead of 130,
        // 17 % off the product at 10^5; docs/static-solver.md, "Session 19".)
        const double li = sr * t.li, lj = sr * t.lj;
        double s[3], du[3], dt[3];
        for (int a = 0; a < 3; ++a) {
          s[a] = li * qi[3 + a] + lj * qj[3 + a];
          dt[a] = sr * (qj[3 + a] - qi[3 + a]);
        }
        for (int a = 0; a < 3; ++a) {
          const int a1 = (a + 1) % 3, a2 = (a + 2) % 3;
          du[a] = (qj[a] - qi[a]) + (n[a1] * s[a2] - n[a2] * s[a1]);
        }
        // K_u du = k_s du + (k_n - k_s)(n . du) n, K_theta dtheta alike with k_b and k_t.
        const double cu = (t.k.normal - t.k.shear) * (n[0] * du[0] + n[1] * du[1] + n[2] * du[2]);
        const double ct = (t.k.twist - t.k.bend) * (n[0] * dt[0] + n[1] * dt[1] + n[2] * dt[2]);
        double Fu[3], M[3], Fxn[3];  // K_u du, sr K_theta dtheta, Fu x n
        for (int a = 0; a < 3; ++a) {
          Fu[a] = t.k.shear * du[a] + cu * n[a];
          M[a] = sr * (t.k.bend * dt[a] + ct * n[a]);
        }
        for (int a = 0; a < 3; ++a) {
          const int a1 = (a + 1) % 3, a2 = (a + 2) % 3;
          Fxn[a] = Fu[a1] * n[a2] - Fu[a2] * n[a1];
        }
        // K q = B^T F + C^T M: (-F, l_i F x n - M) on i, (F, l_j F x n + M) on j (moment rows
        // times sr).
        if (own_i) {
          PetscScalar* yi = y + 6 * std::size_t{si};
          for (int a = 0; a < 3; ++a) {
            yi[a] -= Fu[a];
            yi[3 + a] += li * Fxn[a] - M[a];
          }
        }
        if (own_j) {
          PetscScalar* yj = y + 6 * std::size_t{sj};
          for (int a = 0; a < 3; ++a) {
            yj[a] += Fu[a];
            yj[3 + a] += lj * Fxn[a] + M[a];
          }
        }
      }
    });
    FLEXDEM_PETSC(VecRestoreArray(yv, &y));
    FLEXDEM_PETSC(VecRestoreArrayRead(many ? xg : xv, &xl));
    FLEXDEM_PETSC(PetscLogEventEnd(g_pair_product_event, 0, 0, 0, 0));
  }

  // The finest level's operator of the hierarchy (smoother and residual): the tangent of the
  // set-up as a matrix-free product over its pair points (S0), P's own values. The product reads
  // 88 bytes a pair (its PairTangent and two slots) where P's AIJ rows read 12 bytes a value,
  // 144 values a pair: on the 3·10^4 bench beam 4.9 ms against 14.7 ms per product. P stays
  // for the set-up and for the Jacobi smoother's diagonal.
  std::shared_ptr<const std::vector<PairTangent>> pairs_setup;
  std::shared_ptr<const DiagonalBlocks> diag_setup;
  Mat S0 = nullptr;

  /// A matrix with 6 x 6 blocks of the pattern of `pairs` plus the diagonal blocks, on this
  /// rank's rows (the type's own counts: full rows for AIJ, their upper triangles for SBAIJ).
  void create_blocked(Mat& M, MatType type, const std::vector<PairTangent>& pairs) const {
    const Layout& l = layout;
    const std::size_t nrow = l.row_end - l.row_begin;
    std::vector<std::vector<std::uint32_t>> rowcols(nrow);  // full block rows
    auto add = [&](std::uint32_t gr, std::uint32_t gc) {
      if (gr >= l.row_begin && gr < l.row_end) rowcols[gr - l.row_begin].push_back(gc);
    };
    for (std::size_t r = 0; r < nrow; ++r) rowcols[r].push_back(l.row_begin + static_cast<std::uint32_t>(r));
    for (const PairTangent& p : pairs) {
      const std::uint32_t gi = l.global[p.i], gj = l.global[p.j];
      add(gi, gj), add(gj, gi);
    }
    // Block counts per row in the diagonal and off-diagonal parts, of the full rows and of
    // their upper triangles.
    std::vector<PetscInt> dnnz(nrow), onnz(nrow), dup(nrow), oup(nrow);
    for (std::size_t r = 0; r < nrow; ++r) {
      auto& c = rowcols[r];
      std::sort(c.begin(), c.end());
      c.erase(std::unique(c.begin(), c.end()), c.end());
      const std::uint32_t gr = l.row_begin + static_cast<std::uint32_t>(r);
      for (std::uint32_t g : c) {
        const bool in = g >= l.row_begin && g < l.row_end;
        (in ? dnnz[r] : onnz[r]) += 1;
        if (g >= gr) (in ? dup[r] : oup[r]) += 1;
      }
      std::vector<std::uint32_t>().swap(c);
    }
    const PetscInt nloc = 6 * static_cast<PetscInt>(nrow);
    FLEXDEM_PETSC(MatCreate(PETSC_COMM_WORLD, &M));
    FLEXDEM_PETSC(MatSetSizes(M, nloc, nloc, PETSC_DETERMINE, PETSC_DETERMINE));
    FLEXDEM_PETSC(MatSetBlockSize(M, 6));
    FLEXDEM_PETSC(MatSetType(M, type));
    FLEXDEM_PETSC(MatXAIJSetPreallocation(M, 6, dnnz.data(), onnz.data(), dup.data(), oup.data()));
    FLEXDEM_PETSC(MatSetOption(M, MAT_SYMMETRIC, PETSC_TRUE));
  }

  /// The multigrid set-up's own matrix P, full AIJ rows with block size 6 (what GAMG and
  /// BoomerAMG set up from) of the pattern of `pairs`: filled when the hierarchy is set up
  /// afresh, and kept with it. Every level, the finest one's smoother included, works on the
  /// set-up's tangent: a kept hierarchy whose finest level saw the next tangent's values while
  /// its coarse levels held the old ones stalled CG for thousands of iterations, and one whose
  /// finest smoother follows the current tangent took 870 CG iterations on the reference
  /// specimen where a frozen one took 544 (docs/static-solver.md).
  void create_P(const std::vector<PairTangent>& pairs) {
    create_blocked(P, MATAIJ, pairs);
    // fill_P_rows gives each row whole, sorted, in one call, into a perfect preallocation:
    // PETSc then copies a row instead of searching each value's place (on one process; the
    // option is SeqAIJ's).
    if (mpi_size() == 1) FLEXDEM_PETSC(MatSetOption(P, MAT_SORTED_FULL, PETSC_TRUE));
    if (near_null) FLEXDEM_PETSC(MatSetNearNullSpace(P, near_null));
    P_stale = false;
    P_fresh = true;
  }
  bool P_stale = false;  // P has the pattern of the set-up's pairs, not of the current ones
  bool P_fresh = false;  // P is new: its values' memory not yet touched

  /// P and the hierarchy anew for the current pattern (a set-up after a new pattern). Lets go
  /// of the old matrix and hierarchy before the new ones are made: the Krylov method and the
  /// multigrid hold references to P, and without this the old P (6 KiB per particle) and its
  /// hierarchy lived on beside the new ones until the next set-up (a 10^6-sphere run went from
  /// 16 to over 21 GiB when one new contact candidate appeared).
  void renew_P();

  void refill_P() {
    const auto t0 = std::chrono::steady_clock::now();
    if (P_stale) renew_P();
    // Every value of P's pattern is written below (INSERT_VALUES on whole rows), so there is
    // nothing to zero. A new P's values (4.3 GB at 10^6 particles) are first touched here on
    // the thread team: MatZeroEntries did it on one thread, and its page faults took 16.8 s.
    if (P_fresh) {
      if (mpi_size() == 1) {
        MatInfo info;
        FLEXDEM_PETSC(MatGetInfo(P, MAT_LOCAL, &info));
        const auto nz = static_cast<std::size_t>(info.nz_allocated);
        PetscScalar* a;
        FLEXDEM_PETSC(MatSeqAIJGetArray(P, &a));
        constexpr std::size_t kPiece = std::size_t{1} << 21;  // values (16 MiB)
        parallel::for_each_block((nz + kPiece - 1) / kPiece, [&](std::size_t piece) {
          std::fill(a + piece * kPiece, a + std::min(nz, (piece + 1) * kPiece), 0.0);
        });
        FLEXDEM_PETSC(MatSeqAIJRestoreArray(P, &a));
      }
      P_fresh = false;
    }
    const double s_zero = seconds_since(t0);
    index_P_rows(*pairs_now);
    const double s_index = seconds_since(t0) - s_zero;
    fill_P_rows(*pairs_now, *diag_now);
    free_P_index();
    const double s_fill = seconds_since(t0) - s_zero - s_index;
    FLEXDEM_PETSC(MatAssemblyBegin(P, MAT_FINAL_ASSEMBLY));
    FLEXDEM_PETSC(MatAssemblyEnd(P, MAT_FINAL_ASSEMBLY));
    if (std::getenv("FLEXDEM_NEWTON_DEBUG"))
      fmt::print(stderr, "linear solver: P filled in {:.3f} s: new and zeroed {:.3f}, rows indexed "
                 "{:.3f}, values {:.3f}, assembled {:.3f}\n", seconds_since(t0), s_zero, s_index,
                 s_fill, seconds_since(t0) - s_zero - s_index - s_fill);
    pairs_setup = pairs_now;  // shared, not copied
    diag_setup = diag_now;
    slots_setup = slots_now;
    FLEXDEM_PETSC(MatAssemblyBegin(S0, MAT_FINAL_ASSEMBLY));  // a new state for its users
    FLEXDEM_PETSC(MatAssemblyEnd(S0, MAT_FINAL_ASSEMBLY));
  }

  /// dst[6 r + c] = scale[c] * src[6 a + c] for this rank's rows r (particles a): a vector in SI
  /// units and storage order into PETSc's unknowns.
  void to_local(const std::vector<double>& src, PetscScalar* dst) const {
    for (std::size_t r = 0; r < layout.local.size(); ++r)
      for (int c = 0; c < 6; ++c) dst[6 * r + c] = scale[c] * src[6 * std::size_t{layout.local[r]} + c];
  }
  /// out = K_f^-1 rhs ([6 n], every particle).
  void substitute(const std::vector<double>& rhs, std::vector<double>& out) {
    PetscScalar* v;
    FLEXDEM_PETSC(VecGetArray(b, &v));
    to_local(rhs, v);
    FLEXDEM_PETSC(VecRestoreArray(b, &v));
    FLEXDEM_PETSC(MatSolve(F, b, x));
    ++substitutions;
    gather(out);
  }
  /// out[k] = K_f^-1 rhs[k] for every k in one solve with many right-hand sides: the factor is
  /// read once for all of them (a substitution is bound by reading the factor from memory, so k
  /// columns together cost a fraction of k single ones).
  void substitute_many(const std::vector<const std::vector<double>*>& rhs,
                       const std::vector<std::vector<double>*>& out) {
    const PetscInt nk = static_cast<PetscInt>(rhs.size());
    if (nk == 0) return;
    if (nk == 1) return substitute(*rhs[0], *out[0]);
    const PetscInt nloc = 6 * static_cast<PetscInt>(layout.local.size());
    Mat B, X;
    FLEXDEM_PETSC(MatCreateDense(PETSC_COMM_WORLD, nloc, PETSC_DECIDE, PETSC_DETERMINE, nk,
                                 nullptr, &B));
    FLEXDEM_PETSC(MatCreateDense(PETSC_COMM_WORLD, nloc, PETSC_DECIDE, PETSC_DETERMINE, nk,
                                 nullptr, &X));
    PetscScalar* v;
    PetscInt lda;
    FLEXDEM_PETSC(MatDenseGetLDA(B, &lda));
    FLEXDEM_PETSC(MatDenseGetArray(B, &v));
    for (PetscInt k = 0; k < nk; ++k) to_local(*rhs[k], v + k * lda);
    FLEXDEM_PETSC(MatDenseRestoreArray(B, &v));
    FLEXDEM_PETSC(MatMatSolve(F, B, X));
    ++substitutions;
    for (PetscInt k = 0; k < nk; ++k) {
      Vec col;
      FLEXDEM_PETSC(MatDenseGetColumnVecRead(X, k, &col));
      FLEXDEM_PETSC(VecCopy(col, x));
      FLEXDEM_PETSC(MatDenseRestoreColumnVecRead(X, k, &col));
      gather(*out[k]);
    }
    FLEXDEM_PETSC(MatDestroy(&B));
    FLEXDEM_PETSC(MatDestroy(&X));
  }
  /// The distributed solution x at every particle this rank holds (its owned ones and its
  /// ghosts, in storage order), in SI units (S x).
  void gather(std::vector<double>& out) {
    FLEXDEM_PETSC(VecScatterBegin(toall, x, xall, INSERT_VALUES, SCATTER_FORWARD));
    FLEXDEM_PETSC(VecScatterEnd(toall, x, xall, INSERT_VALUES, SCATTER_FORWARD));
    const PetscScalar* all;
    FLEXDEM_PETSC(VecGetArrayRead(xall, &all));
    out.resize(6 * layout.global.size());
    for (std::size_t k = 0; k < out.size(); ++k) out[k] = scale[k % 6] * all[k];
    FLEXDEM_PETSC(VecRestoreArrayRead(xall, &all));
  }
  /// y <- y - W (I + D U^T W)^-1 D U^T y: from K_f^-1 rhs to P^-1 rhs.
  void correct(std::vector<double>& y) const {
    const std::size_t m = active.size();
    if (m == 0) return;
    std::vector<double> z(m);
    for (std::size_t r = 0; r < m; ++r) {
      const Column& c = cols[active[r]];
      const double* yi = &y[6 * local_of(c.i)];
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

namespace {
PetscErrorCode tangent_mult(Mat M, Vec x, Vec y) {
  void* ctx = nullptr;
  PetscCall(MatShellGetContext(M, &ctx));
  static_cast<LinearSolver::Impl*>(ctx)->tangent_product(x, y);
  return 0;
}
PetscErrorCode setup_mult(Mat M, Vec x, Vec y) {
  void* ctx = nullptr;
  PetscCall(MatShellGetContext(M, &ctx));
  static_cast<LinearSolver::Impl*>(ctx)->setup_product(x, y);
  return 0;
}

// The constrained preconditioner (projected conjugate gradients; Gould, Hribar & Nocedal,
// SIAM J. Sci. Comput. 23 (2001) 1376): with M the multigrid preconditioner of K and C the
// constraints' columns,
//   z = M^-1 r - Z (C^T Z)^-1 C^T M^-1 r,   Z = M^-1 C,
// so that C^T z = 0 for every r. Conjugate gradients on K with it keep every iterate on
// C^T x = 0 and converge to the constrained step K x = r - C lambda. (The orthogonal projection
// of M^-1 r onto C's complement would not do: M^-1 is large along the rigid modes the ground
// stiffness alone holds, and the projected preconditioner took 150 iterations where this takes
// as many as the unconstrained solve.)
// Prolongators with fewer rows are left to PETSc: their products take microseconds.
constexpr std::size_t kThreadedProlongatorRows = 4096;

PetscErrorCode constrained_setup(PC pc) {
  void* ctx = nullptr;
  PetscCall(PCShellGetContext(pc, &ctx));
  auto* d = static_cast<LinearSolver::Impl*>(ctx);
  Mat A, P;
  PetscCall(PCGetOperators(pc, &A, &P));
  (void)A;  // CG's operator, the current tangent; the hierarchy works on the set-up's (assemble())
  // Set up from P; its finest smoother and residual use S0, the same tangent without a matrix
  // (PCSetUseAmat in the constructor).
  // (GAMG's own AIJ prolongators back first: a set-up may reuse them in its Galerkin products.)
  if (d->threaded_levels > 0) unthread_prolongators(d->inner), d->threaded_levels = 0;
  if (d->threaded_operators > 0) unthread_level_operators(d->inner), d->threaded_operators = 0;
  PetscCall(PCSetOperators(d->inner, d->S0, P));
  const auto t_setup = std::chrono::steady_clock::now();
  PetscCall(PCSetUp(d->inner));
  const double s_multigrid = seconds_since(t_setup);
  // GAMG's grid transfers on the thread team (threaded_prolongator.hpp): on one process always,
  // whatever the thread count, so that the bits do not depend on it.
  // The same for the operators of the levels between the finest and the coarsest
  // (threaded_operator.hpp).
  if (d->method == "cg-gamg" && mpi_size() == 1) {
    d->threaded_levels = thread_prolongators(d->inner, kThreadedProlongatorRows);
    d->threaded_operators = thread_level_operators(d->inner, kThreadedProlongatorRows);
  }
  const double s_threading = seconds_since(t_setup) - s_multigrid;
  const bool debug = std::getenv("FLEXDEM_NEWTON_DEBUG") != nullptr;
  if (debug && d->method == "cg-gamg") {
    // The hierarchy, finest level first: what each level's products cost.
    PetscInt nlev = 0;
    PetscCall(PCMGGetLevels(d->inner, &nlev));
    std::string line;
    for (PetscInt lev = nlev - 1; lev >= 0; --lev) {
      KSP smoother;
      PetscCall(PCMGGetSmoother(d->inner, lev, &smoother));
      Mat Al, Pl;
      PetscCall(KSPGetOperators(smoother, &Al, &Pl));
      PetscInt rows = 0, cols = 0;
      PetscCall(MatGetSize(Pl, &rows, &cols));
      MatInfo info;
      PetscCall(MatGetInfo(Pl, MAT_GLOBAL_SUM, &info));
      line += fmt::format(" {}: {} rows, {:.3g} nonzeros ({:.0f} a row);", nlev - 1 - lev, rows,
                          info.nz_used, rows ? info.nz_used / static_cast<double>(rows) : 0.0);
    }
    fmt::print(stderr, "linear solver: hierarchy of {} levels:{}\n", nlev, line);
  }
  d->mg_reset();  // the touching contacts are in P now
  const std::size_t m = d->cvec.size();
  for (Vec& z : d->zvec) PetscCall(VecDestroy(&z));
  for (Vec& z : d->zbase) PetscCall(VecDestroy(&z));
  d->zvec.assign(m, nullptr);
  d->zbase.assign(m, nullptr);
  std::vector<double> G(m * m);
  for (std::size_t k = 0; k < m; ++k) {
    PetscCall(VecDuplicate(d->cvec[k], &d->zvec[k]));
    PetscCall(PCApply(d->inner, d->cvec[k], d->zvec[k]));
    PetscCall(VecDuplicate(d->zvec[k], &d->zbase[k]));
    PetscCall(VecCopy(d->zvec[k], d->zbase[k]));
  }
  for (std::size_t r = 0; r < m; ++r)
    for (std::size_t c = 0; c < m; ++c) {
      PetscScalar v;
      PetscCall(VecDot(d->cvec[r], d->zvec[c], &v));
      G[r * m + c] = v;
    }
  if (m > 0) factor_gram(d->gram, std::move(G), m);
  if (debug)
    fmt::print(stderr, "linear solver: set-up {:.3f} s: multigrid {:.3f}, its levels on the thread "
               "team {:.3f}, M^-1 of the {} constraints {:.3f}\n", seconds_since(t_setup),
               s_multigrid, s_threading, m, seconds_since(t_setup) - s_multigrid - s_threading);
  return 0;
}

PetscErrorCode constrained_apply(PC pc, Vec r, Vec z) {
  void* ctx = nullptr;
  PetscCall(PCShellGetContext(pc, &ctx));
  auto* d = static_cast<LinearSolver::Impl*>(ctx);
  const std::size_t m = d->cvec.size();
  if (m == 0) {
    PetscCall(PCApply(d->inner, r, z));
    d->mg_correct(z);
    return 0;
  }
  // As z = M^-1 (r - C lambda), lambda = (C^T Z)^-1 Z^T r: the same operator, but M^-1 meets a
  // vector that no longer excites the modes only the ground stiffness holds (C^T M^-1 w = 0).
  // Written as M^-1 r - Z lambda it subtracts two vectors some 1e8 times larger than their
  // difference along those modes, and the rounding left in r^T z misled the Krylov method.
  std::vector<PetscScalar> g(m);
  PetscCall(VecMDot(r, static_cast<PetscInt>(m), d->zvec.data(), g.data()));
  std::vector<double> y(g.begin(), g.end());
  d->gram.solve(y);
  for (double& v : y) v = -v;
  PetscCall(VecCopy(r, d->work));
  PetscCall(VecMAXPY(d->work, static_cast<PetscInt>(m), y.data(), d->cvec.data()));
  PetscCall(PCApply(d->inner, d->work, z));
  d->mg_correct(z);  // the support contacts since the set-up
  return 0;
}
}  // namespace

namespace {
/// The multigrid preconditioner inside the constrained one (made anew at the first set-up after
/// the pattern changed, renew_P, so that nothing of the old matrix and hierarchy is held).
void make_inner(LinearSolver::Impl& d, const std::string& method) {
  FLEXDEM_PETSC(PCCreate(PETSC_COMM_WORLD, &d.inner));
  if (method == "cg-gamg") {
    FLEXDEM_PETSC(PCSetType(d.inner, PCGAMG));
    // Measured on the reference specimen (docs/static-solver.md): dropping the weak graph
    // edges below 0.02 and one smoothing step per level took the solve from 35 s to 24 s.
    // With the finest level matrix-free (S0), a second step costs less than the iterations
    // it saves: 384 CG iterations and 1 set-up instead of 553 and 2 on the reference
    // specimen, the 10^4 bench beam 4.7-5.0 s instead of 6.7-7.1 s (three steps 5.3-8.2 s),
    // 3·10^4 27-30 s instead of 36-40 s (docs/static-solver.md). The user's own
    // -pc_gamg_threshold / -mg_levels_ksp_max_it override these.
    PetscReal threshold = 0.02;
    FLEXDEM_PETSC(PCGAMGSetThreshold(d.inner, &threshold, 1));
    PetscBool has = PETSC_FALSE;
    FLEXDEM_PETSC(PetscOptionsHasName(nullptr, nullptr, "-mg_levels_ksp_max_it", &has));
    if (!has) FLEXDEM_PETSC(PetscOptionsSetValue(nullptr, "-mg_levels_ksp_max_it", "2"));
    // The Galerkin products' intermediate data (on several ranks: the transposed prolongator
    // and the gathered rows of the other ranks) freed once the coarse matrix is made, instead
    // of kept for a numeric-only redo that this solver never asks for (a set-up is always a
    // full one): on two processes the 3·10^4 bench beam peaked at 355 MiB per process instead
    // of 410, in the same time. (A user's -pc_gamg_reuse_interpolation true needs them: then
    // also -mat_product_clear false.)
    FLEXDEM_PETSC(PetscOptionsHasName(nullptr, nullptr, "-mat_product_clear", &has));
    if (!has) FLEXDEM_PETSC(PetscOptionsSetValue(nullptr, "-mat_product_clear", "true"));
    // A set-up on the same pattern reuses the last one's prolongators (PETSc 3.18's default,
    // set here because unthread_prolongators is there for it), but the Chebyshev smoothers
    // estimate their eigenvalues from the new operators, with CG: GAMG's own estimates come from
    // its prolongator smoothing, which a reuse skips, and with the old ones the smoothers of a
    // thousand times stiffer tangent diverged (test a_set_up_again_on_the_same_pattern_gives_
    // the_step_of_a_fresh_solver). On the 10^5 bench beam: 42.9 s, 283 CG iterations, against
    // 42.7 s and 290 with the old estimates and 46.0 s and 303 with no reuse. (GMRES estimates,
    // PETSc's default, kept 37 MiB more there.) The user's -pc_gamg_* / -mg_levels_esteig_*
    // options override these.
    FLEXDEM_PETSC(PCGAMGSetReuseInterpolation(d.inner, PETSC_TRUE));
    FLEXDEM_PETSC(PCGAMGSetUseSAEstEig(d.inner, PETSC_FALSE));
    FLEXDEM_PETSC(PetscOptionsHasName(nullptr, nullptr, "-mg_levels_esteig_ksp_type", &has));
    if (!has) FLEXDEM_PETSC(PetscOptionsSetValue(nullptr, "-mg_levels_esteig_ksp_type", "cg"));
  } else {
    FLEXDEM_PETSC(PCSetType(d.inner, PCHYPRE));
    FLEXDEM_PETSC(PCHYPRESetType(d.inner, "boomeramg"));
  }
  // The user's PETSc options (-pc_*) override the choices here.
  FLEXDEM_PETSC(PCSetFromOptions(d.inner));
  // GAMG's finest smoother and residual on the operator (S0), its set-up on P.
  if (method == "cg-gamg") FLEXDEM_PETSC(PCSetUseAmat(d.inner, PETSC_TRUE));
}

}  // namespace

void LinearSolver::Impl::renew_P() {
  FLEXDEM_PETSC(KSPReset(ksp));
  FLEXDEM_PETSC(KSPSetResidualHistory(ksp, nullptr, PETSC_DECIDE, PETSC_TRUE));
  // (PCReset of GAMG left two references to P: its smoothers' Krylov methods keep theirs.)
  FLEXDEM_PETSC(PCDestroy(&inner));
  make_inner(*this, method);
  // Only P itself still refers to the old P, so that MatDestroy frees it.
  PetscInt refs = 0;
  FLEXDEM_PETSC(PetscObjectGetReference(reinterpret_cast<PetscObject>(P), &refs));
  if (refs != 1)  // (checked in every build: an old P held on is 6 KiB per particle)
    throw std::logic_error(fmt::format("LinearSolver: {} references to the old P", refs));
  FLEXDEM_PETSC(MatDestroy(&P));
  create_P(*pairs_now);
}

LinearSolver::LinearSolver(const Layout& layout, const std::string& method,
                           const std::vector<double>& px, const std::vector<double>& py,
                           const std::vector<double>& pz, double rtol, double length_m)
    : impl_(std::make_unique<Impl>(layout)), method_(method) {
  petsc_init();
  Impl& d = *impl_;
  if (!(length_m > 0) || !std::isfinite(length_m))
    throw std::logic_error("LinearSolver: the rotations' length must be positive");
  for (int c = 3; c < 6; ++c) d.scale[c] = 1.0 / length_m;
  d.symmetric = method == "cholesky";
  d.method = method;
  const PetscInt nloc = 6 * static_cast<PetscInt>(layout.row_end - layout.row_begin);
  FLEXDEM_PETSC(VecCreateMPI(PETSC_COMM_WORLD, nloc, PETSC_DETERMINE, &d.b));
  FLEXDEM_PETSC(VecSetBlockSize(d.b, 6));
  FLEXDEM_PETSC(VecDuplicate(d.b, &d.x));
  {
    // The solution's scatter to the rows of the particles this rank holds, in storage order.
    std::vector<PetscInt> rows(layout.global.begin(), layout.global.end());
    IS is;
    FLEXDEM_PETSC(VecCreateSeq(PETSC_COMM_SELF, 6 * static_cast<PetscInt>(rows.size()), &d.xall));
    FLEXDEM_PETSC(ISCreateBlock(PETSC_COMM_SELF, 6, static_cast<PetscInt>(rows.size()), rows.data(),
                                PETSC_COPY_VALUES, &is));
    FLEXDEM_PETSC(VecScatterCreate(d.x, is, d.xall, nullptr, &d.toall));
    FLEXDEM_PETSC(ISDestroy(&is));
  }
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
    // The natural norm sqrt(r^T z): with constraints the residual K x - b converges to the
    // constraints' reaction C lambda, not to zero, while the preconditioned residual z (which
    // lies on C^T z = 0) does go to zero.
    FLEXDEM_PETSC(KSPSetNormType(d.ksp, KSP_NORM_NATURAL));
    // A solve with a kept preconditioner that needs more than 1000 iterations is started again
    // with a fresh one (solve()).
    FLEXDEM_PETSC(KSPSetTolerances(d.ksp, rtol, 0.0, PETSC_DEFAULT, 1000));
    FLEXDEM_PETSC(KSPSetResidualHistory(d.ksp, nullptr, PETSC_DECIDE, PETSC_TRUE));
    make_inner(d, method);
    // Near-null space: the six rigid-body modes, three translations and three rotations about
    // the centroid (u = e x (x - c), theta = e), orthonormalised.
    // The centroid over every particle (each rank sums its own, in storage order): every rank's
    // rows must turn about the same point.
    double c[3] = {0, 0, 0};
    const double nn = static_cast<double>(layout.rank_begin.back());
    for (std::size_t a = 0; a < px.size(); ++a)
      if (layout.owned[a]) c[0] += px[a] / nn, c[1] += py[a] / nn, c[2] += pz[a] / nn;
    for (double& v : c) v = mpi_sum(v);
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
    FLEXDEM_PETSC(MatNullSpaceCreate(PETSC_COMM_WORLD, PETSC_FALSE, 6, modes, &d.near_null));
    for (auto& v : modes) FLEXDEM_PETSC(VecDestroy(&v));
  } else {
    throw std::logic_error("LinearSolver: unknown method " + method);
  }
  // PETSc options given by the user (test.petsc_options, or the command line of PETSc) override
  // the choices above: -ksp_* for the Krylov method, -pc_* for the multigrid preconditioner
  // inside the constrained one (iterative methods).
  FLEXDEM_PETSC(KSPSetFromOptions(d.ksp));
  if (d.inner) {
    FLEXDEM_PETSC(MatCreateShell(PETSC_COMM_WORLD, nloc, nloc, PETSC_DETERMINE, PETSC_DETERMINE,
                                 &d, &d.S0));
    FLEXDEM_PETSC(MatShellSetOperation(d.S0, MATOP_MULT,
                                       reinterpret_cast<void (*)(void)>(setup_mult)));
    FLEXDEM_PETSC(MatSetBlockSize(d.S0, 6));
    FLEXDEM_PETSC(MatSetOption(d.S0, MAT_SYMMETRIC, PETSC_TRUE));
    FLEXDEM_PETSC(PCSetType(pc, PCSHELL));
    FLEXDEM_PETSC(PCShellSetContext(pc, &d));
    FLEXDEM_PETSC(PCShellSetSetUp(pc, constrained_setup));
    FLEXDEM_PETSC(PCShellSetApply(pc, constrained_apply));
    FLEXDEM_PETSC(PCShellSetName(pc, "constrained multigrid"));
  }
}


void LinearSolver::set_constraints(const std::vector<std::vector<double>>& C) {
  Impl& d = *impl_;
  if (method_ == "cholesky")
    throw std::logic_error("LinearSolver::set_constraints: for the iterative methods only");
  // A kept hierarchy keeps M^-1 of the leading columns that have not changed: the translations
  // in x and y do not depend on the positions, and modified Gram–Schmidt makes a column from
  // those before it, so their orthonormal columns and M^-1 of them have the same bits as at the
  // last call. Only the turns (yaw, roll), which move with the particles, need their V-cycles:
  // two per increment instead of four (at 10^6 particles a V-cycle is about 1.5 s).
  const bool kept = d.factor_valid && !d.rebuild_pc && d.inner && d.zbase.size() == C.size() &&
                    d.cvec.size() == C.size() && d.c_raw.size() == C.size();
  std::size_t same = 0;
  if (kept)
    while (same < C.size() && C[same] == d.c_raw[same]) ++same;
  // The least over the ranks: each compares the particles it holds, and what follows is
  // collective (a rank whose share of a turn did not change still makes that column anew).
  same = static_cast<std::size_t>(-mpi_max(-static_cast<double>(same)));
  for (std::size_t k = same; k < d.cvec.size(); ++k) FLEXDEM_PETSC(VecDestroy(&d.cvec[k]));
  d.cvec.resize(C.size(), nullptr);
  for (std::size_t k = same; k < C.size(); ++k) {
    Vec& v = d.cvec[k];
    FLEXDEM_PETSC(VecDuplicate(d.b, &v));
    PetscScalar* a;
    FLEXDEM_PETSC(VecGetArray(v, &a));
    d.to_local(C[k], a);  // in the unknowns PETSc sees, C^T S x' = 0: the columns S c
    FLEXDEM_PETSC(VecRestoreArray(v, &a));
    for (std::size_t j = 0; j < k; ++j) {  // modified Gram–Schmidt: the same span, conditioned
      PetscScalar dot;
      FLEXDEM_PETSC(VecDot(v, d.cvec[j], &dot));
      FLEXDEM_PETSC(VecAXPY(v, -dot, d.cvec[j]));
    }
    FLEXDEM_PETSC(VecNormalize(v, nullptr));
  }
  d.c_raw = C;
  if (!d.work) FLEXDEM_PETSC(VecDuplicate(d.b, &d.work));
  if (!d.factor_valid || d.rebuild_pc || !d.inner) {
    d.rebuild_pc = true;  // Z = M^-1 C is made with the set-up
    return;
  }
  // A kept hierarchy (a new increment, whose constraint vectors moved with the particles): its
  // M^-1 C afresh for the columns that changed, a V-cycle each; the support update corrects
  // them before the next solve.
  for (std::size_t k = same; k < d.zvec.size(); ++k) FLEXDEM_PETSC(VecDestroy(&d.zvec[k]));
  for (std::size_t k = same; k < d.zbase.size(); ++k) FLEXDEM_PETSC(VecDestroy(&d.zbase[k]));
  d.zvec.resize(C.size(), nullptr);
  d.zbase.resize(C.size(), nullptr);
  for (std::size_t k = same; k < C.size(); ++k) {
    FLEXDEM_PETSC(VecDuplicate(d.b, &d.zbase[k]));
    FLEXDEM_PETSC(VecDuplicate(d.b, &d.zvec[k]));
    FLEXDEM_PETSC(PCApply(d.inner, d.cvec[k], d.zbase[k]));
  }
}

void LinearSolver::release_operator() {
  impl_->pairs_now.reset();
  impl_->diag_now.reset();
}

LinearSolver::~LinearSolver() {
  Impl& d = *impl_;
  for (Vec& v : d.cvec) VecDestroy(&v);
  for (Vec& v : d.zvec) VecDestroy(&v);
  for (Vec& v : d.zbase) VecDestroy(&v);
  if (d.inner) PCDestroy(&d.inner);
  if (d.work) VecDestroy(&d.work);
  if (d.col_u) VecDestroy(&d.col_u);
  if (d.col_w) VecDestroy(&d.col_w);
  if (d.P) MatDestroy(&d.P);
  if (d.S0) MatDestroy(&d.S0);
  if (d.near_null) MatNullSpaceDestroy(&d.near_null);
  if (d.ksp) KSPDestroy(&d.ksp);
  if (d.A) MatDestroy(&d.A);
  if (d.toall) VecScatterDestroy(&d.toall);
  d.slots_now.reset();  // (their scatters before PETSc's objects they came from)
  d.slots_setup.reset();
  if (d.xall) VecDestroy(&d.xall);
  if (d.x) VecDestroy(&d.x);
  if (d.b) VecDestroy(&d.b);
}

void LinearSolver::assemble(const Evaluation& ev, const std::vector<double>& ground) {
  assemble_impl(ev, ground, nullptr);
}

void LinearSolver::assemble_taking_pairs(Evaluation& ev, const std::vector<double>& ground) {
  assemble_impl(ev, ground, &ev.pairs);
  std::vector<PairTangent>().swap(ev.pairs);  // empty whether or not the method kept them
}

void LinearSolver::assemble_impl(const Evaluation& ev, const std::vector<double>& ground,
                                 std::vector<PairTangent>* take) {
  Impl& d = *impl_;
  const Layout& l = d.layout;
  const std::size_t nrow = l.row_end - l.row_begin;
  const bool iterative = !d.symmetric;
  // The pattern: every pair's two ends, plus each particle's diagonal block.
  std::vector<std::uint64_t> pattern;
  pattern.reserve(ev.pairs.size());
  for (const PairTangent& p : ev.pairs) pattern.push_back((std::uint64_t{p.i} << 32) | p.j);
  // Decided together: a rank's pairs are those with an end in its slab, so a contact candidate
  // that appears in one slab changes one rank's pattern only, and what follows (the slots' ghost
  // scatter, the factor's new matrix) is collective: one rank deciding alone left the other
  // waiting in another collective call for ever (a 10^6 run on two processes).
  const bool new_pattern = mpi_max(!d.A || pattern != d.pattern ? 1.0 : 0.0) > 0.0;
  if (std::getenv("FLEXDEM_NEWTON_DEBUG") && new_pattern) fmt::print(stderr, "linear solver: new pattern ({} pairs)\n", ev.pairs.size());
  if (new_pattern) {
    if (!iterative) {
      // The factor's matrix is the tangent's upper triangle (SBAIJ): a third of the memory of
      // the full AIJ matrix.
      if (d.A) FLEXDEM_PETSC(MatDestroy(&d.A));
      d.create_blocked(d.A, MATSBAIJ, ev.pairs);
      FLEXDEM_PETSC(MatSetOption(d.A, MAT_IGNORE_LOWER_TRIANGULAR, PETSC_TRUE));
      // The tangent is definite (the laws' material tangents are semi-definite, the ground
      // stiffness makes the sum definite): MUMPS then factors without pivoting (its SYM = 1),
      // 10 % faster on the reference specimen than as a general symmetric matrix.
      FLEXDEM_PETSC(MatSetOption(d.A, MAT_SPD, PETSC_TRUE));
      d.factor_valid = false;
    } else {
      if (!d.A) {
        // CG's operator is the current tangent without a matrix: its product is made from the
        // pair points and the diagonal blocks (Impl::tangent_product), 0.8 KiB per particle
        // where the SBAIJ matrix took 2.2 KiB, and nothing to assemble at each iteration.
        const PetscInt nloc = 6 * static_cast<PetscInt>(nrow);
        FLEXDEM_PETSC(MatCreateShell(PETSC_COMM_WORLD, nloc, nloc, PETSC_DETERMINE,
                                     PETSC_DETERMINE, &d, &d.A));
        FLEXDEM_PETSC(MatShellSetOperation(d.A, MATOP_MULT,
                                           reinterpret_cast<void (*)(void)>(tangent_mult)));
        FLEXDEM_PETSC(MatSetBlockSize(d.A, 6));
        FLEXDEM_PETSC(MatSetOption(d.A, MAT_SYMMETRIC, PETSC_TRUE));
      }
      d.slots_now = d.make_slots(ev.pairs);
      if (!d.P) {
        d.create_P(ev.pairs);
        d.factor_valid = false;
      } else {
        // The kept hierarchy and its P stay those of the set-up's pattern, with its own slots
        // for its finest level (S0), until the next set-up makes them anew for the current one
        // (refill_P; the preconditioner only sets how many iterations a solve takes). A new
        // pattern is a contact candidate that appeared, as a rule still open, so that the
        // tangent is the same: a set-up for it took some 45 s of a 10^6-sphere run.
        d.P_stale = true;
      }
    }
    d.pattern = std::move(pattern);
  } else if (!iterative) {
    FLEXDEM_PETSC(MatZeroEntries(d.A));
  }
  // Iterative methods: is the kept hierarchy still good for this tangent? It only sets how many
  // Krylov iterations a solve takes, never its answer. It is set up afresh when a solve takes
  // more than twice the iterations of the first solve after the last set-up (solve()), and
  // kept through a new pattern (above). The support contacts that touched, opened or stiffened since are taken in by a
  // low-rank update of it (Impl::mg_update): without one, a contact the preconditioner lacked
  // left it far too soft along the mode that contact holds and CG stalled for thousands of
  // iterations, and every change of the touching set, or a contact twice as stiff, meant a
  // new set-up (18 of 37 Newton iterations on the reference specimen).
  bool fill_P = false;
  if (iterative) {
    if (!d.factor_valid) d.rebuild_pc = true;
    d.springs_now = all_springs(ev.springs, l);
    fill_P = d.rebuild_pc;
  }
  // The factor's matrix A: each rank adds the block rows of the particles it owns, the blocks on
  // or above the diagonal (the diagonal block whole). (The iterative methods' operator is the
  // pair points themselves; P is filled from them in refill_P.)
  PetscScalar blk[2][36];
  double K[12][12];
  if (!iterative) {
    for (const PairTangent& p : ev.pairs) {
      const PetscInt g[2] = {static_cast<PetscInt>(l.global[p.i]), static_cast<PetscInt>(l.global[p.j])};
      p.block(K);
      for (int side = 0; side < 2; ++side) {
        const std::uint32_t a = side == 0 ? p.i : p.j;
        if (!l.owned[a]) continue;
        const PetscInt row = g[side];
        for (int other = 0; other < 2; ++other) {
          for (int r = 0; r < 6; ++r)
            for (int c = 0; c < 6; ++c)
              blk[other][6 * r + c] = d.scale[r] * K[6 * side + r][6 * other + c] * d.scale[c];
          if (g[other] >= row)
            FLEXDEM_PETSC(MatSetValuesBlocked(d.A, 1, &row, 1, &g[other], blk[other], ADD_VALUES));
        }
      }
    }
  }
  // Diagonal blocks: the supports' contacts (the evaluation's selves, summed in their order),
  // then the ground stiffness on the diagonal.
  DiagonalBlocks diag;
  for (const SelfBlock& sb : ev.selves)
    if (l.owned[sb.i]) diag.rows.push_back(l.global[sb.i] - l.row_begin);
  std::sort(diag.rows.begin(), diag.rows.end());
  diag.rows.erase(std::unique(diag.rows.begin(), diag.rows.end()), diag.rows.end());
  diag.blocks.assign(36 * diag.rows.size(), 0.0);
  for (const SelfBlock& sb : ev.selves) {
    if (!l.owned[sb.i]) continue;
    double* b = diag.block(l.global[sb.i] - l.row_begin);
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) b[6 * r + c] += d.scale[r] * sb.K[r][c] * d.scale[c];
  }
  diag.ground.resize(6 * nrow);
  for (std::size_t r = 0; r < nrow; ++r) {
    const std::uint32_t a = l.local[r];
    for (int c = 0; c < 6; ++c)
      diag.ground[6 * r + c] = d.scale[c] * ground[6 * std::size_t{a} + c] * d.scale[c];
  }
  for (std::size_t q = 0; q < diag.rows.size(); ++q)
    for (int c = 0; c < 6; ++c) diag.blocks[36 * q + 7 * c] += diag.ground[6 * diag.rows[q] + c];
  if (!iterative) {
    double b[36];
    for (std::size_t r = 0; r < nrow; ++r) {
      if (const double* D = diag.block(r)) {
        std::copy(D, D + 36, b);
      } else {
        std::fill(b, b + 36, 0.0);
        for (int c = 0; c < 6; ++c) b[7 * c] = diag.ground[6 * r + c];
      }
      const PetscInt row = static_cast<PetscInt>(l.row_begin + r);
      FLEXDEM_PETSC(MatSetValuesBlocked(d.A, 1, &row, 1, &row, b, ADD_VALUES));
    }
  }
  // (For the shell: a new state, so that the Krylov method sees a new operator.)
  FLEXDEM_PETSC(MatAssemblyBegin(d.A, MAT_FINAL_ASSEMBLY));
  FLEXDEM_PETSC(MatAssemblyEnd(d.A, MAT_FINAL_ASSEMBLY));
  if (iterative) {
    // Taken over from the evaluation (assemble_taking_pairs, newton.cpp), else copied: a copy beside
    // the set-up's pairs and the evaluation's own was a third 80 bytes a pair at the peak.
    d.pairs_now = take ? std::make_shared<const std::vector<PairTangent>>(std::move(*take))
                       : std::make_shared<const std::vector<PairTangent>>(ev.pairs);
    d.diag_now = std::make_shared<const DiagonalBlocks>(std::move(diag));
    if (fill_P) d.refill_P();
  }
  if (!iterative) {
    // The factor of the next solve is made for this matrix.
    FLEXDEM_PETSC(KSPSetReusePreconditioner(d.ksp, PETSC_FALSE));
    FLEXDEM_PETSC(KSPSetOperators(d.ksp, d.A, d.A));
    d.factor_valid = false;
  } else {
    FLEXDEM_PETSC(KSPSetReusePreconditioner(d.ksp, d.rebuild_pc ? PETSC_FALSE : PETSC_TRUE));
    FLEXDEM_PETSC(KSPSetOperators(d.ksp, d.A, d.P));
  }
}

void LinearSolver::multiply(const std::vector<double>& x, std::vector<double>& y) {
  Impl& d = *impl_;
  if (!d.A) throw std::logic_error("LinearSolver::multiply: nothing assembled");
  PetscScalar* v;
  FLEXDEM_PETSC(VecGetArray(d.b, &v));
  const Layout& l = d.layout;
  for (std::size_t r = 0; r < l.local.size(); ++r)  // x' = S^-1 x
    for (int c = 0; c < 6; ++c) v[6 * r + c] = x[6 * std::size_t{l.local[r]} + c] / d.scale[c];
  FLEXDEM_PETSC(VecRestoreArray(d.b, &v));
  FLEXDEM_PETSC(MatMult(d.A, d.b, d.x));
  d.gather(y);  // S y'
  for (std::size_t k = 0; k < y.size(); ++k) {  // y = S^-1 y' = K x
    const double sc = d.scale[k % 6];
    y[k] /= sc * sc;
  }
}

void LinearSolver::set_rtol(double rtol) {
  PetscInt maxit;
  PetscReal r, a, dt;
  FLEXDEM_PETSC(KSPGetTolerances(impl_->ksp, &r, &a, &dt, &maxit));
  FLEXDEM_PETSC(KSPSetTolerances(impl_->ksp, rtol, a, dt, maxit));
}

void LinearSolver::factor(const Evaluation& ev, const std::vector<double>& ground,
                          const std::map<int, std::vector<double>>& kept_rhs) {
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
  for (const SupportSpring& sp : all_springs(ev.springs, d.layout)) {
    const std::uint64_t key = (std::uint64_t{sp.i} << 32) | sp.body;
    d.col_of[key] = d.cols.size();
    d.cols.push_back(Impl::Column{sp.i, {sp.n[0], sp.n[1], sp.n[2]}, sp.k, {}});
  }
  // The columns the next iterations need for certain, in one solve: W of every touching contact
  // (a Hertz contact's stiffness changes with its overlap at every iteration) and the kept
  // right-hand sides.
  std::vector<std::vector<double>> units;
  std::vector<const std::vector<double>*> rhs;
  std::vector<std::vector<double>*> out;
  units.reserve(d.cols.size());
  for (Impl::Column& col : d.cols) {
    if (col.k_ref == 0.0) continue;
    std::vector<double>& e = units.emplace_back(6 * d.layout.global.size(), 0.0);
    for (int k = 0; k < 3; ++k) e[6 * d.local_of(col.i) + k] = col.n[k];
    rhs.push_back(&e);
    out.push_back(&col.w);
  }
  for (const auto& [key, r] : kept_rhs) {
    rhs.push_back(&r);
    out.push_back(&d.kept[key]);
  }
  d.substitute_many(rhs, out);
}

bool LinearSolver::has_factor() const { return impl_->F != nullptr && impl_->factor_valid; }

void LinearSolver::update_supports(const Evaluation& ev) {
  Impl& d = *impl_;
  const std::vector<double> dc =
      support_changes(d.cols, d.col_of, all_springs(ev.springs, d.layout), [](const SupportSpring& sp) {
        return Impl::Column{sp.i, {sp.n[0], sp.n[1], sp.n[2]}, 0.0, {}};
      });
  d.active.clear();
  d.d.clear();
  std::vector<double> e;
  for (std::size_t c = 0; c < d.cols.size(); ++c) {
    if (dc[c] == 0.0) continue;
    Impl::Column& col = d.cols[c];
    if (col.w.empty()) {
      e.assign(6 * d.layout.global.size(), 0.0);
      for (int k = 0; k < 3; ++k) e[6 * d.local_of(col.i) + k] = col.n[k];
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
      const double* w = &d.cols[d.active[c]].w[6 * d.local_of(cr.i)];
      C[r * m + c] += d.d[r] * (cr.n[0] * w[0] + cr.n[1] * w[1] + cr.n[2] * w[2]);
    }
  }
  factor_capacitance(d.cap, std::move(C), m);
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
  LinearStats st;
  // (A retry inside the solve refills P from the operator's pair tangents.)
  if (!d.symmetric && (!d.pairs_now || !d.diag_now))
    throw std::logic_error("LinearSolver::solve: no tangent since release_operator(): assemble first");
  {
    PetscScalar* v;
    FLEXDEM_PETSC(VecGetArray(d.b, &v));
    d.to_local(rhs, v);
    FLEXDEM_PETSC(VecRestoreArray(d.b, &v));
  }
  KSPConvergedReason reason = KSP_CONVERGED_ITERATING;
  PetscInt its = 0;
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!d.symmetric) {
      // A kept preconditioner gets three times the iterations of its first solve (and 20):
      // past that a fresh one is cheaper.
      PetscReal rt, at, dt;
      PetscInt mx;
      FLEXDEM_PETSC(KSPGetTolerances(d.ksp, &rt, &at, &dt, &mx));
      FLEXDEM_PETSC(KSPSetTolerances(d.ksp, rt, at, dt,
                                     d.rebuild_pc ? 1000 : 3 * d.its_fresh + 20));
    }
    auto t0 = std::chrono::steady_clock::now();
    FLEXDEM_PETSC(KSPSetUp(d.ksp));
    PC pc;
    FLEXDEM_PETSC(KSPGetPC(d.ksp, &pc));
    FLEXDEM_PETSC(PCSetUp(pc));
    const bool fresh = d.symmetric ? !d.factor_valid : d.rebuild_pc;
    if (!d.symmetric) d.mg_update();
    st.refactored = st.refactored || fresh;
    d.factor_valid = true;
    st.seconds_setup += seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    FLEXDEM_PETSC(KSPSolve(d.ksp, d.b, d.x));
    st.seconds_solve += seconds_since(t0);
    FLEXDEM_PETSC(KSPGetConvergedReason(d.ksp, &reason));
    FLEXDEM_PETSC(KSPGetIterationNumber(d.ksp, &its));
    if (reason == KSP_DIVERGED_INDEFINITE_PC && !d.symmetric) {
      // r^T z no longer positive: rounding, once the natural norm has fallen by 1e6 or more
      // (the constrained preconditioner subtracts the large responses along the modes only
      // the ground stiffness holds). The iterate is then as good as converged.
      PetscReal rn = 0, r0 = 0;
      FLEXDEM_PETSC(KSPGetResidualNorm(d.ksp, &rn));
      const PetscReal* hist = nullptr;
      PetscInt nh = 0;
      FLEXDEM_PETSC(KSPGetResidualHistory(d.ksp, &hist, &nh));
      if (nh > 0) r0 = hist[0];
      if (nh > 0 && rn <= 1e-6 * r0) reason = KSP_CONVERGED_RTOL;
    }
    st.iterations += static_cast<int>(std::max<PetscInt>(its, 1));
    if (d.symmetric) break;
    if (fresh) d.its_fresh = static_cast<int>(its);
    d.rebuild_pc = its > 2 * d.its_fresh + 5;
    if (reason >= 0 || fresh) break;
    // A kept preconditioner that fails (an earlier tangent whose soft modes the supports
    // now hold, e.g. the beam before it rests on them): once more with a fresh one.
    d.rebuild_pc = true;
    d.refill_P();  // a new state: set up afresh
    FLEXDEM_PETSC(KSPSetOperators(d.ksp, d.A, d.P));
    FLEXDEM_PETSC(KSPSetReusePreconditioner(d.ksp, PETSC_FALSE));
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
  d.gather(dq);
  return st;
}

}  // namespace flexdem::quasi_static
