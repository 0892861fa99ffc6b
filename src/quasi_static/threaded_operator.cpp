#include "quasi_static/threaded_operator.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

#include "core/parallel.hpp"
#include "quasi_static/seqaij_access.hpp"

namespace flexdem::quasi_static {

namespace {

using detail::Rows;

// Rows of the same columns taken together, at most this many (a 6 x 6 block's rows).
constexpr std::size_t kGroupRows = 8;
// Tasks of about this many rows, cut between groups (any cut gives the same bits).
constexpr std::size_t kRowsPerTask = 2048;

struct Operator {
  Mat aij = nullptr;  // referenced
  PetscInt n = 0;
  std::vector<PetscInt> group;  // [groups + 1] first rows: group g is rows [group[g], group[g + 1])
  std::vector<std::size_t> task;  // [tasks + 1] first groups
};

Operator* context(Mat S) {
  void* ctx = nullptr;
  MatShellGetContext(S, &ctx);
  return static_cast<Operator*>(ctx);
}

PetscErrorCode destroy(void* ctx) {
  auto* p = static_cast<Operator*>(ctx);
  PetscCall(MatDestroy(&p->aij));
  delete p;
  return 0;
}

// y = A x, or y = b - A x with b.
void apply(const Operator& op, const PetscScalar* x, const PetscScalar* b, PetscScalar* y) {
  const Rows r(op.aij);
  parallel::for_each_block(op.task.size() - 1, [&](std::size_t t) {
    for (std::size_t g = op.task[t]; g < op.task[t + 1]; ++g) {
      const PetscInt r0 = op.group[g], rows = op.group[g + 1] - r0;
      const PetscInt len = r.ia[r0 + 1] - r.ia[r0];
      const PetscInt* cols = r.ja + r.ia[r0];
      double s[kGroupRows] = {};
      const PetscScalar* v[kGroupRows];
      for (PetscInt q = 0; q < rows; ++q) v[q] = r.va + r.ia[r0 + q];
      for (PetscInt k = 0; k < len; ++k) {
        const double xk = x[cols[k]];
        for (PetscInt q = 0; q < rows; ++q) s[q] += v[q][k] * xk;
      }
      for (PetscInt q = 0; q < rows; ++q) y[r0 + q] = b ? b[r0 + q] - s[q] : s[q];
    }
  });
}

PetscErrorCode mult(Mat S, Vec x, Vec y) {
  const detail::Arrays v(x, nullptr, y);
  apply(*context(S), v.xa, nullptr, v.ya);
  return 0;
}

PetscErrorCode residual(Mat S, Vec b, Vec x, Vec r) {
  const PetscScalar* ba;
  PetscCall(VecGetArrayRead(b, &ba));
  {
    const detail::Arrays v(x, nullptr, r);
    apply(*context(S), v.xa, ba, v.ya);
  }
  PetscCall(VecRestoreArrayRead(b, &ba));
  return 0;
}

void must(PetscErrorCode rc, const char* what) {
  if (rc != 0)
    throw std::logic_error(fmt::format("threaded operator: {} failed with error code {}", what, rc));
}

bool is_ours(Mat S) {
  PetscBool shell = PETSC_FALSE;
  must(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(S), MATSHELL, &shell), "type");
  if (!shell) return false;
  void (*op)(void) = nullptr;
  must(MatShellGetOperation(S, MATOP_MULT, &op), "MatShellGetOperation");
  return op == reinterpret_cast<void (*)(void)>(mult);
}

/// f(level, its smoother) for every level of `mg` but the coarsest (0) and the finest.
template <class F>
void each_middle_level(PC mg, F&& f) {
  PetscInt levels = 0;
  must(PCMGGetLevels(mg, &levels), "PCMGGetLevels");
  for (PetscInt l = 1; l + 1 < levels; ++l) {
    KSP smoother = nullptr;
    must(PCMGGetSmoother(mg, l, &smoother), "PCMGGetSmoother");
    f(l, smoother);
  }
}

}  // namespace

Mat make_threaded_operator(Mat aij) {
  PetscBool seq = PETSC_FALSE;
  must(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(aij), MATSEQAIJ, &seq), "type");
  if (!seq) throw std::logic_error("threaded operator: not a SeqAIJ matrix");
  PetscInt nrow = 0, ncol = 0;
  must(MatGetSize(aij, &nrow, &ncol), "MatGetSize");
  if (nrow != ncol) throw std::logic_error("threaded operator: not a square matrix");
  auto* op = new Operator;
  op->aij = aij;
  must(PetscObjectReference(reinterpret_cast<PetscObject>(aij)), "PetscObjectReference");
  op->n = nrow;
  {
    const Rows r(aij);
    // Consecutive rows with the same columns form a group, up to kGroupRows of them.
    for (PetscInt i = 0; i < nrow;) {
      op->group.push_back(i);
      const PetscInt len = r.ia[i + 1] - r.ia[i];
      PetscInt e = i + 1;
      while (e < nrow && e - i < static_cast<PetscInt>(kGroupRows) &&
             r.ia[e + 1] - r.ia[e] == len &&
             std::memcmp(r.ja + r.ia[e], r.ja + r.ia[i], sizeof(PetscInt) * len) == 0)
        ++e;
      i = e;
    }
    op->group.push_back(nrow);
  }
  const std::size_t groups = op->group.size() - 1;
  op->task.push_back(0);
  for (std::size_t g = 0; g < groups; ++g)
    if (static_cast<std::size_t>(op->group[g + 1] - op->group[op->task.back()]) >= kRowsPerTask)
      op->task.push_back(g + 1);
  if (op->task.back() != groups) op->task.push_back(groups);

  PetscInt mloc, nloc;
  must(MatGetLocalSize(aij, &mloc, &nloc), "MatGetLocalSize");
  Mat S = nullptr;
  must(MatCreateShell(PetscObjectComm(reinterpret_cast<PetscObject>(aij)), mloc, nloc, nrow, ncol,
                      op, &S),
       "MatCreateShell");
  must(MatShellSetContextDestroy(S, destroy), "MatShellSetContextDestroy");
  must(MatShellSetOperation(S, MATOP_MULT, reinterpret_cast<void (*)(void)>(mult)), "MATOP_MULT");
  must(MatShellSetOperation(S, MATOP_RESIDUAL, reinterpret_cast<void (*)(void)>(residual)),
       "MATOP_RESIDUAL");
  return S;
}

int thread_level_operators(PC mg, std::size_t min_rows) {
  int wrapped = 0;
  each_middle_level(mg, [&](PetscInt l, KSP smoother) {
    Mat A = nullptr, B = nullptr;
    must(KSPGetOperators(smoother, &A, &B), "KSPGetOperators");
    PetscBool seq = PETSC_FALSE;
    must(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(A), MATSEQAIJ, &seq), "type");
    PetscInt rows = 0, cols = 0;
    must(MatGetSize(A, &rows, &cols), "MatGetSize");
    if (!seq || static_cast<std::size_t>(rows) < min_rows) return;
    Mat S = make_threaded_operator(A);
    // The smoother multiplies by the shell; its preconditioner (Jacobi) keeps the AIJ.
    must(KSPSetOperators(smoother, S, B), "KSPSetOperators");
    must(PCMGSetResidual(mg, l, PCMGResidualDefault, S), "PCMGSetResidual");
    must(MatDestroy(&S), "MatDestroy");
    ++wrapped;
  });
  return wrapped;
}

int unthread_level_operators(PC mg) {
  int restored = 0;
  each_middle_level(mg, [&](PetscInt l, KSP smoother) {
    Mat A = nullptr, B = nullptr;
    must(KSPGetOperators(smoother, &A, &B), "KSPGetOperators");
    if (!is_ours(A)) return;
    Mat aij = context(A)->aij;
    must(PetscObjectReference(reinterpret_cast<PetscObject>(aij)), "PetscObjectReference");
    must(KSPSetOperators(smoother, aij, B), "KSPSetOperators");
    must(PCMGSetResidual(mg, l, PCMGResidualDefault, aij), "PCMGSetResidual");
    must(MatDestroy(&aij), "MatDestroy");
    ++restored;
  });
  return restored;
}

}  // namespace flexdem::quasi_static
