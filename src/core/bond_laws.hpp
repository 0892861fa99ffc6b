#pragma once
// The registered bond laws: a State holds one table of each (core/bond_table.hpp, BondSetOf), and
// the bond stage, the failure stage, the state file, the checkpoint, the state hash, the
// energies and the dt estimate iterate over them. A new bond law is its header in laws/ (the
// interface: laws/bond_pair.hpp) plus one line in the list below. Their order is the order of
// the tables in files and in the step; append new laws at the end, so files keep their layout.
#include <string_view>

#include "core/bonds.hpp"
#include "laws/linear_spring.hpp"

namespace flexdem {

using BondSetBase = BondSetOf<
    Bonds,                              // laws::ParallelBond, Potyondy & Cundall (2004)
    BondTable<laws::LinearSpring>       // a central spring network
    >;

struct BondSet : BondSetBase {
  /// The parallel-bond table: the law the generator and the bending test bond specimens with.
  Bonds& parallel() { return std::get<0>(tables); }
  const Bonds& parallel() const { return std::get<0>(tables); }
};

namespace detail {
template <class... T>
constexpr bool unique_law_names(const BondSetOf<T...>*) {
  constexpr std::string_view names[] = {T::Law::name...};
  for (std::size_t a = 0; a < sizeof...(T); ++a)
    for (std::size_t b = a + 1; b < sizeof...(T); ++b)
      if (names[a] == names[b]) return false;
  return true;
}
}  // namespace detail
static_assert(detail::unique_law_names(static_cast<const BondSetBase*>(nullptr)),
              "each registered bond law has its own name");
static_assert(std::is_same_v<std::tuple_element_t<0, decltype(BondSetBase::tables)>, Bonds>,
              "the parallel bond is the first table (files of version <= 2 hold only it)");

}  // namespace flexdem
