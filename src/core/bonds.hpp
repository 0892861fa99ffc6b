#pragma once
// Bond store: struct of arrays, every array has shape [n_bonds]. Bonds are kept sorted by
// (id_i, id_j) with id_i < id_j, so a bond's identity is its particle-id pair and the order of
// per-particle force sums never depends on storage order (ARCHITECTURE.md, "Determinism").
#include <cstdint>
#include <vector>

#include "core/aligned.hpp"

namespace flexdem {

/// Which law a bond follows. Only the Potyondy–Cundall parallel bond exists today; the tag keeps
/// room for other laws (viscoelastic, with failure) without changing the store's layout.
enum class BondLaw : std::uint8_t { parallel = 0 };

struct Bonds {
  // ---- cold: identity ----
  std::vector<std::int64_t> id_i, id_j; // particle ids, id_i < id_j
  std::vector<BondLaw> law;
  // ---- hot: topology and parameters ----
  avec<std::uint32_t> i, j;  // storage indices of the particles (refreshed if storage changes)
  avec<double> kn;           // normal stiffness per unit area [N/m^3]
  avec<double> kt;           // tangential stiffness per unit area [N/m^3]
  avec<double> rb;           // bond radius [m]
  avec<double> hertz_k;      // 4/3 E* sqrt(R*) of the pair's physical radii [N/m^1.5], spec §2
  avec<std::uint8_t> intact; // 1 while the bond carries load; room for a failure criterion
  // ---- hot: history (spec §3 "State"), loads acting on particle j ----
  avec<double> tension;        // T [N], positive when stretched
  avec<double> fsx, fsy, fsz;  // shear force Fs [N]
  avec<double> mn;             // twisting moment Mn about n [N m]
  avec<double> msx, msy, msz;  // bending moment Ms [N m]
  avec<double> nx, ny, nz;     // unit normal i->j at the end of the previous step

  std::size_t size() const { return id_i.size(); }
  /// Appends a bond with zero loads; `n` is the current unit normal from i to j.
  void add(std::int64_t pid_i, std::int64_t pid_j, std::uint32_t si, std::uint32_t sj, double kn_,
           double kt_, double rb_, double hertz_k_, double n_x, double n_y, double n_z);
  /// Sorts every array by (id_i, id_j). Requires id_i < id_j for every bond.
  void sort_by_ids();
  void clear();
};

}  // namespace flexdem
