#pragma once
// Bond store: struct of arrays, every array has shape [n_bonds]. Bonds are kept sorted by
// (id_i, id_j) with id_i < id_j, so a bond's identity is its particle-id pair and the order of
// per-particle force sums never depends on storage order (ARCHITECTURE.md, "Determinism").
#include <array>
#include <cstdint>
#include <vector>

#include "core/aligned.hpp"
#include "laws/parallel_bond.hpp"

namespace flexdem {

/// Which law a bond follows. Only the Potyondy–Cundall parallel bond exists today; the tag keeps
/// room for other laws (viscoelastic, with failure) without changing the store's layout.
enum class BondLaw : std::uint8_t { parallel = 0 };

struct Bonds {
  /// The law whose columns the table holds (one law per table).
  using Law = laws::ParallelBond;
  /// Its columns, in file order (names, units, parameter or history).
  static constexpr const auto& fields = Law::fields;

  // ---- cold: identity ----
  std::vector<std::int64_t> id_i, id_j; // particle ids, id_i < id_j
  std::vector<BondLaw> law;
  // ---- hot: topology ----
  avec<std::uint32_t> i, j;  // storage indices of the particles (refreshed if storage changes)
  avec<std::uint8_t> intact; // 1 while the bond carries load; room for a failure criterion
  // ---- hot: the law's parameters and history, col[c] has shape [n_bonds] for each
  // Law::Column c (parallel bond: kn, kt [N/m^3], rb [m], hertz_k [N/m^1.5] = 4/3 E* sqrt(R*) of
  // the physical radii; tension T [N], positive when stretched, shear force Fs [N], twisting
  // moment Mn and bending moment Ms [N m], all acting on particle j; the unit normal i->j at the
  // end of the previous step) ----
  std::array<avec<double>, Law::n_columns> col;

  std::size_t size() const { return id_i.size(); }
  /// Appends a parallel bond with zero loads; `n` is the current unit normal from i to j.
  void add(std::int64_t pid_i, std::int64_t pid_j, std::uint32_t si, std::uint32_t sj, double kn_,
           double kt_, double rb_, double hertz_k_, double n_x, double n_y, double n_z);
  /// Sorts every array by (id_i, id_j). Requires id_i < id_j for every bond.
  void sort_by_ids();
  void clear();
};

}  // namespace flexdem
