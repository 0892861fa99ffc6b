#pragma once
// The tangent as a matrix-free operator (the iterative methods' CG operator and the finest
// level of their multigrid hierarchy): y = S K S x over the pair points of an evaluation and the
// diagonal blocks, in PETSc's unknowns (u, l theta; quasi_static/unknowns.hpp). For each pair
// the springs' response to the relative motion of its point (laws/pair_stiffness.hpp),
// K q = B^T K_u B q + C^T K_theta C q, is added into the rows this rank owns; each row sums its
// pairs in their fixed order, so y has the same bits on any number of threads and ranks. The
// operator reads 88 bytes a pair (its PairTangent and two slots) where an AIJ matrix of the
// same tangent reads 12 bytes a value, 144 values a pair.
#include <petscvec.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "quasi_static/layout.hpp"
#include "quasi_static/row_blocks.hpp"
#include "quasi_static/system.hpp"

namespace flexdem::quasi_static {

/// The tangent's diagonal blocks besides the pairs' own, in PETSc's units: the ground stiffness,
/// a diagonal on every row, and the supports' contacts, a 6 x 6 block on the few rows they
/// touch. 48 bytes a row where a dense block on every row took 288 (0.29 GB at 10^6 particles,
/// read at every product of CG's operator and the finest level's).
struct DiagonalBlocks {
  std::vector<double> ground;       // [6 rows]
  std::vector<std::uint32_t> rows;  // the rows with a support block, ascending
  std::vector<double> blocks;       // [36 per entry of rows]: support blocks, ground on their diagonal
  /// The block of row r if it has one, else nullptr (r's diagonal is then ground[6 r ..]).
  const double* block(std::size_t r) const;
  double* block(std::size_t r);
};
/// The diagonal blocks of this rank's rows: the evaluation's support blocks (its selves, summed
/// in their order) plus the ground stiffness ([6 n] SI, per particle held), scaled by
/// scale[6] into PETSc's units.
DiagonalBlocks diagonal_blocks(const Evaluation& ev, const std::vector<double>& ground,
                               const Layout& layout, const double (&scale)[6]);

/// Where the product reads each pair's two ends, for one pattern of pairs: slot s of the local
/// array x_l = [this rank's rows | its ghost rows], 6 unknowns each; s < rows: an owned row.
/// With several ranks x_l is gathered from x by one scatter of the owned and ghost rows.
struct PairSlots {
  std::vector<std::uint32_t> slot;  // [2 pairs]
  RowBlocks blocks;                 // rows: this rank's; items: the pairs with an end in them
  Vec xg = nullptr;                 // x_l (several ranks)
  VecScatter toghost = nullptr;
  PairSlots() = default;
  PairSlots(const PairSlots&) = delete;
  PairSlots& operator=(const PairSlots&) = delete;
  ~PairSlots();
};
/// The slots of `pairs` under `layout`; `x` is a vector of the rows' distribution (the scatter's
/// source).
std::shared_ptr<const PairSlots> make_slots(const std::vector<PairTangent>& pairs,
                                            const Layout& layout, Vec x);

/// One tangent as an operator: its pair points, diagonal blocks and slots, shared with whoever
/// else holds the same tangent (the current tangent's and the hierarchy's set-up are the same
/// arrays until the next assemble).
struct PairOperator {
  std::shared_ptr<const std::vector<PairTangent>> pairs;
  std::shared_ptr<const DiagonalBlocks> diag;
  std::shared_ptr<const PairSlots> slots;
  const Layout* layout = nullptr;
  double rotation_scale = 1;  // scale[3]: theta = rotation_scale * (the unknown)

  bool ready() const { return pairs && diag && slots; }
  void release() { pairs.reset(), diag.reset(); }
  /// y = S K S x (PETSc vectors of this rank's rows).
  void multiply(Vec x, Vec y) const;
};

}  // namespace flexdem::quasi_static
