#pragma once
// The bond store of a State: a table of Potyondy–Cundall parallel bonds (core/bond_table.hpp),
// the law every bond of a specimen follows today. Other laws have their own tables
// (BondTable<Law>) driven by the same stage (step/bond_stage.hpp).
#include <cstdint>

#include "core/bond_table.hpp"
#include "laws/parallel_bond.hpp"

namespace flexdem {

struct Bonds : BondTable<laws::ParallelBond> {
  using BondTable::add_row;
  /// Appends a parallel bond with zero loads and strengths that never break; `n` is the current
  /// unit normal from i to j. Parameters: kn, kt [N/m^3], rb [m], hertz_k [N/m^1.5].
  void add(std::int64_t pid_i, std::int64_t pid_j, std::uint32_t si, std::uint32_t sj, double kn_,
           double kt_, double rb_, double hertz_k_, double n_x, double n_y, double n_z);
  void clear() { *this = Bonds{}; }
};

}  // namespace flexdem
