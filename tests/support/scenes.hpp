#pragma once
// Small builders for tests: a one-material model and helpers to add particles and bonds directly
// through the engine API (no config files), so physics tests state exactly what they set up.
#include <cmath>
#include <numbers>

#include "core/model.hpp"
#include "core/state.hpp"
#include "scene/bonding.hpp"
#include "scene/lattice.hpp"

namespace flexdem::testing {

/// Reference alumina (spec §1) with the given restitution and friction for particle pairs.
inline Model alumina_model(double dt_s, double restitution = 1.0, double friction = 0.0,
                           double skin_m = 2e-6) {
  Model m;
  m.materials.push_back(Material{});
  m.dt_s = dt_s;
  m.neighbor_skin_m = skin_m;
  m.finalize_pairs(restitution, friction);
  return m;
}

/// 4/3 E* sqrt(R*) for two physical radii of the model's material 0 (spec §2).
inline double hertz_k(const Model& m, double ri, double rj) {
  const double Rs = ri * rj / (ri + rj);
  return 4.0 / 3.0 * m.pp(0, 0).E_star_Pa * std::sqrt(Rs);
}

/// Adds a bond between storage indices a and b with the current normal.
inline void bond(const Model& m, State& s, std::uint32_t a, std::uint32_t b, double kn, double kt,
                 double rb) {
  const Particles& p = s.particles;
  const Vec3 d = p.pos(b) - p.pos(a);
  const Vec3 n = d / norm(d);
  s.bonds.parallel().add(p.id[a], p.id[b], a, b, kn, kt, rb, hertz_k(m, p.radius[a], p.radius[b]), n.x, n.y,
              n.z);
}

/// A simple-cubic lattice of n[0] x n[1] x n[2] spheres of radius r at centre distance d, centred
/// at the origin, every pair with a surface gap of at most max_gap bonded with kn, kt, rb.
inline void bonded_lattice(const Model& m, State& s, std::array<std::int64_t, 3> n, double d,
                           double r, double kn, double kt, double rb, double max_gap) {
  LatticeSpec ls;
  ls.n = n;
  ls.spacing_m = d;
  ls.radius_m = r;
  add_lattice(ls, s.particles);
  BondSpec bs;
  bs.kn_N_m3 = kn, bs.kt_N_m3 = kt, bs.radius_m = rb, bs.rule = "gap", bs.max_gap_m = max_gap;
  create_bonds(m, s, bs);
}

}  // namespace flexdem::testing
