#pragma once
// Which rank owns which particle in the static solve: slabs along x. The particles sorted by x
// (ties by storage index) are cut into contiguous ranges of equal count, one per MPI rank; each
// rank assembles and solves the block rows of the particles it owns. Vectors of the solver are
// [6 n] arrays in storage order over the particles the rank holds: every particle, or in a
// distributed run its slab with the ghosts (quasi_static/slab.hpp).
#include <cstdint>
#include <vector>

namespace flexdem::quasi_static {

/// Over the particles a rank holds (n of them): every particle (slab_layout), or with a
/// distributed run its slab's owned particles and ghosts; the rows count every particle
/// (rank_begin.back()).
struct Layout {
  std::vector<std::uint32_t> global;  // [n] global block row of each particle (storage order)
  std::vector<std::uint32_t> local;   // particles this rank owns, by global row
  std::vector<std::uint8_t> owned;    // [n] 1 where this rank owns the particle
  std::uint32_t row_begin = 0, row_end = 0;  // this rank's global block rows
  std::vector<std::uint32_t> rank_begin;     // [ranks + 1] first global row of each rank

  std::size_t particles() const { return global.size(); }
  std::size_t rows() const { return row_end - row_begin; }      // this rank's
  std::size_t total_rows() const { return rank_begin.back(); }  // every particle
  bool owns_row(std::uint32_t g) const { return g >= row_begin && g < row_end; }
};

/// The layout of every particle (centres x [m]) for this rank of the MPI ranks.
Layout slab_layout(const std::vector<double>& x);
/// The same for rank `rank` of `ranks` (tests; no MPI needed).
Layout slab_layout(const std::vector<double>& x, int rank, int ranks);

}  // namespace flexdem::quasi_static
