#pragma once
// The factored tangent inverse (test.linear_solver = "cholesky"): a sparse Cholesky factor K_f
// of the tangent's upper triangle (SBAIJ) by MUMPS, on one or many ranks, kept across Newton
// iterations and increments: modified Newton.
//   - The supports' contacts since K_f are taken in by the Woodbury support update
//     (support_update.hpp), whose columns W = K_f^-1 U live here as [6 n] vectors.
//   - The step of the constrained problem by its range-space form: with K Z = C and S = C^T Z,
//       dq <- dq - Z S^-1 C^T dq,
//     so that C^T dq = 0. Z = P^-1 C from K_f^-1 C kept since the factor: the constraint
//     vectors move with the particles by about 1e-3 of their size over a test, and any Z keeps
//     the constraints exactly.
//   - The step corrected by the secants of the last iterations (secant_memory.hpp); the plain
//     step is the fallback.
//   - A new factor when there is none, when a full step lowered the residual by less than a
//     factor of 4 (kRefactorRatio), or when no step along a stale factor's direction lowered it.
// Every particle is held on every rank (the support update reads its columns at any contact).
#include <petscksp.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "quasi_static/secant_memory.hpp"
#include "quasi_static/support_update.hpp"
#include "quasi_static/tangent_inverse.hpp"
#include "quasi_static/unknowns.hpp"

namespace flexdem::quasi_static {

class FactoredTangent;

/// The factor's support columns: W's columns as [6 n] vectors over every particle.
struct FactorColumns {
  using Handle = std::vector<double>;
  using Col = SupportColumn<Handle>;
  using Cols = std::vector<const Col*>;
  FactoredTangent* owner = nullptr;
  void clear() {}
  void make(Col& c);
  void dots(const Cols& cols, const std::vector<double>& y, std::vector<double>& out) const;
  void column_dots(const Cols& cols, const Col& c, std::vector<double>& out) const;
  void add(const Cols& cols, const std::vector<double>& g, std::vector<double>& y) const;
};

class FactoredTangent final : public TangentInverse {
 public:
  /// Modified Newton: a full step that lowers the residual 2-norm by less than this factor makes
  /// the next iteration factor the tangent afresh.
  static constexpr double kRefactorRatio = 0.25;

  /// `layout` must hold every particle (slab_layout); `length_m` scales the rotations.
  FactoredTangent(const Layout& layout, double rtol, double length_m);
  ~FactoredTangent() override;

  // ---- TangentInverse ----
  const std::string& method() const override { return method_; }
  void begin(const std::vector<std::vector<double>>& C, const Dot& dot) override;
  bool needs_tangent() const override { return !has_factor() || refactor_; }
  bool tangent_at_full_step() const override { return false; }
  void prepare(Evaluation& ev, const std::vector<double>& ground, TangentStats& st) override;
  void solve(const std::vector<double>& f, double rtol, std::vector<double>& dq,
             std::vector<double>& fallback, TangentStats& st) override;
  bool stale() const override { return since_factor_ > 0; }
  void taken(const std::vector<double>& q, const std::vector<double>& q_next, double alpha,
             double before, double after, bool fell_back) override;
  void rejected(bool refresh, bool fell_back) override;

  // ---- The factor itself (tests) ----
  /// Assembles the evaluation's tangent plus diag(ground) and factors it: K_f. Its support
  /// springs become the reference of the updates. The columns of W of the touching contacts and
  /// K_f^-1 kept_rhs[k] (the right-hand sides of apply_kept) are solved here, in one solve with
  /// many right-hand sides.
  void factor(const Evaluation& ev, const std::vector<double>& ground,
              const std::vector<std::vector<double>>& kept_rhs = {});
  bool has_factor() const { return F_ != nullptr && factor_valid_; }
  /// P for the evaluation's support springs: new contacts get their column of W.
  void update_supports(const Evaluation& ev);
  /// out = P^-1 rhs.
  void apply(const std::vector<double>& rhs, std::vector<double>& out);
  /// out = P^-1 rhs where K_f^-1 rhs was solved once for this factor under `key` (the factor's
  /// kept_rhs, or the first call's rhs).
  void apply_kept(std::size_t key, const std::vector<double>& rhs, std::vector<double>& out);
  /// y = K x with the last factored tangent.
  void multiply(const std::vector<double>& x, std::vector<double>& y);
  /// Substitutions with the factor so far (one per solve with P, one per solve of many columns).
  int substitutions() const { return substitutions_; }

 private:
  friend struct FactorColumns;
  void assemble(const Evaluation& ev, const std::vector<double>& ground);
  /// out = K_f^-1 rhs.
  void substitute(const std::vector<double>& rhs, std::vector<double>& out);
  /// out[k] = K_f^-1 rhs[k] for every k in one solve with many right-hand sides: the factor is
  /// read once for all of them (a substitution is bound by reading the factor from memory).
  void substitute_many(const std::vector<const std::vector<double>*>& rhs,
                       const std::vector<std::vector<double>*>& out);
  /// c . v over every particle (each rank adds those it owns).
  double dot_owned(const std::vector<double>& c, const std::vector<double>& v) const;
  std::size_t local_of(std::uint32_t row) const { return row_local_[row]; }

  std::string method_ = "cholesky";
  const Layout& layout_;
  Unknowns unknowns_;
  Mat A_ = nullptr;      // the tangent's upper triangle (SBAIJ)
  KSP ksp_ = nullptr;    // PCCHOLESKY by MUMPS
  Mat F_ = nullptr;      // the factor K_f (owned by the preconditioner)
  bool factor_valid_ = false;
  std::vector<std::uint64_t> pattern_;  // the pairs the matrix was preallocated for
  std::vector<std::uint32_t> row_local_;  // [rows] storage index of each global row
  SupportUpdate<FactorColumns> support_;
  std::vector<std::vector<double>> kept_;  // K_f^-1 of the kept right-hand sides, by key
  int substitutions_ = 0;

  // Newton's side: the constraints, the secants and when to factor afresh.
  std::vector<std::vector<double>> C_;   // [k][6 n]
  std::vector<std::vector<double>> Z_;   // [k][6 n] P^-1 C
  Dot dot_;
  SecantMemory secants_;
  std::vector<double> step_;             // the step taken (for the secants)
  bool refactor_ = false;
  int since_factor_ = 0;
};

}  // namespace flexdem::quasi_static
