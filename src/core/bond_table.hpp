#pragma once
// A bond table: the bonds of one law, struct of arrays, every array of shape [n_bonds]. Bonds are
// kept sorted by (id_i, id_j) with id_i < id_j, so a bond's identity is its particle-id pair and
// the order of per-particle force sums never depends on storage order (ARCHITECTURE.md,
// "Determinism"). The law's parameter and history columns come from its field list
// (Law::fields, laws/field.hpp): a new law brings its own columns and the table needs no change.
// A State holds one table per registered law (BondSetOf below, core/bond_laws.hpp).
#include <algorithm>
#include <array>
#include <cstdint>
#include <numeric>
#include <tuple>
#include <type_traits>
#include <stdexcept>
#include <vector>

#include "core/aligned.hpp"

namespace flexdem {

template <class LawT>
struct BondTable {
  using Law = LawT;
  /// The law's columns, in file order (names, units, parameter or history).
  static constexpr const auto& fields = Law::fields;
  using Row = std::array<double, Law::n_columns>;

  // ---- cold: identity ----
  std::vector<std::int64_t> id_i, id_j;  // particle ids, id_i < id_j
  // ---- hot: topology ----
  avec<std::uint32_t> i, j;   // storage indices of the particles (refreshed if storage changes)
  avec<std::uint8_t> intact;  // 1 while the bond carries load, 0 once broken (spec §8)
  // ---- hot: the law's parameters and history, col[c] of shape [n_bonds] per Law::Column c ----
  std::array<avec<double>, Law::n_columns> col;

  std::size_t size() const { return id_i.size(); }

  /// Appends an intact bond with the law's columns `row`; with pid_i > pid_j the ends are
  /// swapped and the law turns the row around (Law::swap_ends, e.g. a normal that flips).
  void add_row(std::int64_t pid_i, std::int64_t pid_j, std::uint32_t si, std::uint32_t sj,
               Row row) {
    if (pid_i > pid_j) {
      std::swap(pid_i, pid_j);
      std::swap(si, sj);
      Law::swap_ends(row);
    }
    if (pid_i == pid_j) throw std::invalid_argument("a bond needs two different particles");
    id_i.push_back(pid_i), id_j.push_back(pid_j);
    i.push_back(si), j.push_back(sj);
    intact.push_back(1);
    for (std::size_t c = 0; c < Law::n_columns; ++c) col[c].push_back(row[c]);
  }

  /// Sorts every array by (id_i, id_j). Requires id_i < id_j for every bond.
  void sort_by_ids() {
    std::vector<std::size_t> order(size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return id_i[a] != id_i[b] ? id_i[a] < id_i[b] : id_j[a] < id_j[b];
    });
    auto permute = [&](auto& v) {
      std::decay_t<decltype(v)> out(v.size());
      for (std::size_t k = 0; k < order.size(); ++k) out[k] = v[order[k]];
      v.swap(out);
    };
    permute(id_i), permute(id_j), permute(i), permute(j), permute(intact);
    for (auto& c : col) permute(c);
  }

  void clear() { *this = BondTable{}; }
};

/// One table per law, in registration order (core/bond_laws.hpp). Everything that handles bonds
/// in general (the step's bond and failure stages, exclusions, files, hashes, energies, the dt
/// estimate) iterates over the tables with for_each; code that builds bonds of one law asks
/// for its table with of<Law>(). Storage order across tables is registration order, then bond
/// id within a table.
template <class... Tables>
struct BondSetOf {
  std::tuple<Tables...> tables;

  /// The table of law L.
  template <class L>
  BondTable<L>& of() {
    return std::get<index_of<L>()>(tables);
  }
  template <class L>
  const BondTable<L>& of() const {
    return std::get<index_of<L>()>(tables);
  }
  /// f(table) for each table, in registration order.
  template <class F>
  void for_each(F&& f) {
    std::apply([&](auto&... t) { (f(t), ...); }, tables);
  }
  template <class F>
  void for_each(F&& f) const {
    std::apply([&](const auto&... t) { (f(t), ...); }, tables);
  }
  /// Bonds of every law.
  std::size_t size() const {
    std::size_t n = 0;
    for_each([&](const auto& t) { n += t.size(); });
    return n;
  }
  /// Bonds of every law that no longer carry load.
  std::size_t broken() const {
    std::size_t n = 0;
    for_each([&](const auto& t) {
      for (std::uint8_t v : t.intact) n += v == 0;
    });
    return n;
  }
  void clear() {
    for_each([](auto& t) { t.clear(); });
  }

  template <class L>
  static constexpr std::size_t index_of() {
    constexpr bool match[] = {std::is_same_v<typename Tables::Law, L>...};
    for (std::size_t k = 0; k < sizeof...(Tables); ++k)
      if (match[k]) return k;
    return sizeof...(Tables);
  }
  static constexpr std::size_t n_laws = sizeof...(Tables);
};

}  // namespace flexdem
