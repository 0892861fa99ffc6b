#include "step/gather.hpp"

#include "core/blocks.hpp"
#include "core/reduce.hpp"

#include <array>
#include <cmath>
#include <tuple>

namespace flexdem {

namespace {
/// Adds the loads of one particle's pair entries. A pair is stored with id_i < id_j, so in a list
/// sorted by partner id the entries where the particle is j (smaller partner ids) come first, then
/// those where it is i. The first run adds slot[3..8] = (F_j, M_j) into `as_j`, the second adds
/// slot[0..5] = (M_i, F_j) into `as_i`; each sums in partner-id order, in registers.
inline void add_loads(const Partners& pt, const PairLoads& L, std::size_t a, double (&as_i)[6],
                      double (&as_j)[6]) {
  const double* base = L.v.data();
  std::uint32_t k = pt.offset[a];
  const std::uint32_t end = pt.offset[a + 1];
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0, s5 = 0;
  for (; k < end && (pt.entry[k] & 1u); ++k) {
    const double* v = base + (pt.entry[k] >> 1) * PairLoads::kStride + 3;
    s0 += v[0], s1 += v[1], s2 += v[2], s3 += v[3], s4 += v[4], s5 += v[5];
  }
  as_j[0] = s0, as_j[1] = s1, as_j[2] = s2, as_j[3] = s3, as_j[4] = s4, as_j[5] = s5;
  s0 = s1 = s2 = s3 = s4 = s5 = 0;
  for (; k < end; ++k) {
    const double* v = base + (pt.entry[k] >> 1) * PairLoads::kStride;
    s0 += v[0], s1 += v[1], s2 += v[2], s3 += v[3], s4 += v[4], s5 += v[5];
  }
  as_i[0] = s0, as_i[1] = s1, as_i[2] = s2, as_i[3] = s3, as_i[4] = s4, as_i[5] = s5;
}
/// add_loads for contacts with forces only (Workspace::contact_forces_only): the same sums of
/// F_j, in the same order, from [n_pairs][3]; the moment sums are +0, as add_loads' sums of zero
/// moments are.
inline void add_forces(const Partners& pt, const avec<double>& F, std::size_t a,
                       double (&as_i)[6], double (&as_j)[6]) {
  const double* base = F.data();
  std::uint32_t k = pt.offset[a];
  const std::uint32_t end = pt.offset[a + 1];
  double s0 = 0, s1 = 0, s2 = 0;
  for (; k < end && (pt.entry[k] & 1u); ++k) {
    const double* v = base + (pt.entry[k] >> 1) * 3;
    s0 += v[0], s1 += v[1], s2 += v[2];
  }
  as_j[0] = s0, as_j[1] = s1, as_j[2] = s2, as_j[3] = 0.0, as_j[4] = 0.0, as_j[5] = 0.0;
  s0 = s1 = s2 = 0;
  for (; k < end; ++k) {
    const double* v = base + (pt.entry[k] >> 1) * 3;
    s0 += v[0], s1 += v[1], s2 += v[2];
  }
  as_i[0] = 0.0, as_i[1] = 0.0, as_i[2] = 0.0, as_i[3] = s0, as_i[4] = s1, as_i[5] = s2;
}
/// Adds a particle's bond records (step/bond_segments.hpp) in segment order: F (3), M (3).
inline void add_bond_sums(const BondSegments& seg, std::size_t a, double (&out)[6]) {
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0, s5 = 0;
  for (std::uint32_t k = seg.offset[a]; k < seg.offset[a + 1]; ++k) {
    const double* v = seg.acc.data() + std::size_t{seg.record[k]} * BondSegments::kStride;
    s0 += v[0], s1 += v[1], s2 += v[2], s3 += v[3], s4 += v[4], s5 += v[5];
  }
  out[0] = s0, out[1] = s1, out[2] = s2, out[3] = s3, out[4] = s4, out[5] = s5;
}
}  // namespace

void gather_pair_loads(Particles& p, const Workspace& w) {
  const std::size_t n = p.size();
  // The bond tables that hold bonds, in registration order.
  std::array<const BondSegments*, std::tuple_size_v<BondWork>> tables{};
  std::size_t n_tables = 0;
  std::apply(
      [&](const auto&... bw) {
        ((bw.segments.li.empty() ? void() : void(tables[n_tables++] = &bw.segments)), ...);
      },
      w.bonds);
  const bool contacts = !w.contact_partners.offset.empty();
  for_blocks(n, [&](std::size_t a0, std::size_t a1) {
    for (std::size_t a = a0; a < a1; ++a) {
      double b[6] = {0, 0, 0, 0, 0, 0};
      double ci[6] = {0, 0, 0, 0, 0, 0}, cj[6] = {0, 0, 0, 0, 0, 0};
      if (n_tables > 0) add_bond_sums(*tables[0], a, b);
      for (std::size_t t = 1; t < n_tables; ++t) {  // a second law: its sums add on
        double bt[6];
        add_bond_sums(*tables[t], a, bt);
        for (int q = 0; q < 6; ++q) b[q] += bt[q];
      }
      if (contacts) {
        if (w.contact_forces_only) add_forces(w.contact_partners, w.contact_forces, a, ci, cj);
        else add_loads(w.contact_partners, w.contact_loads, a, ci, cj);
      }
      // Contacts: +F_j where the particle is j, -F_j where it is i; moments add.
      p.fx[a] = b[0] + (cj[0] - ci[3]);
      p.fy[a] = b[1] + (cj[1] - ci[4]);
      p.fz[a] = b[2] + (cj[2] - ci[5]);
      p.tx[a] = b[3] + (ci[0] + cj[3]);
      p.ty[a] = b[4] + (ci[1] + cj[4]);
      p.tz[a] = b[5] + (ci[2] + cj[5]);
    }
  });
}

DampingEnergy apply_damping_and_constraints(const Model& m, State& s) {
  Particles& p = s.particles;
  const double g = m.viscous_damping_per_s, al = m.local_damping, dt = m.dt_s;
  const auto r = deterministic_sum<2>(p.size(), [&](std::size_t a, std::array<double, 2>& acc) {
    if (p.motion[a] == Motion::prescribed) {
      // The constraint supplies -F to keep v fixed; its power is -F.v.
      acc[1] -= (p.fx[a] * p.vx[a] + p.fy[a] * p.vy[a] + p.fz[a] * p.vz[a] + p.tx[a] * p.wx[a] +
                 p.ty[a] * p.wy[a] + p.tz[a] * p.wz[a]) *
                dt;
      return;
    }
    if (al > 0) {
      // Cundall's local damping: a force component pushing along the motion is reduced by
      // alpha |F|, one pushing against it is increased by as much; its power is -alpha |F| |v|.
      // Zero where the particle is in equilibrium (F = 0), so the static state is not changed.
      double* f[6] = {&p.fx[a], &p.fy[a], &p.fz[a], &p.tx[a], &p.ty[a], &p.tz[a]};
      const double v[6] = {p.vx[a], p.vy[a], p.vz[a], p.wx[a], p.wy[a], p.wz[a]};
      for (int k = 0; k < 6; ++k) {
        const double d = al * std::abs(*f[k]);
        if (v[k] > 0) *f[k] -= d, acc[0] += d * v[k] * dt;
        else if (v[k] < 0) *f[k] += d, acc[0] -= d * v[k] * dt;
      }
    }
    if (g <= 0) return;
    const double m_ = 1.0 / p.inv_mass[a], I = 1.0 / p.inv_inertia[a];
    p.fx[a] -= g * m_ * p.vx[a], p.fy[a] -= g * m_ * p.vy[a], p.fz[a] -= g * m_ * p.vz[a];
    p.tx[a] -= g * I * p.wx[a], p.ty[a] -= g * I * p.wy[a], p.tz[a] -= g * I * p.wz[a];
    acc[0] += g *
              (m_ * (p.vx[a] * p.vx[a] + p.vy[a] * p.vy[a] + p.vz[a] * p.vz[a]) +
               I * (p.wx[a] * p.wx[a] + p.wy[a] * p.wy[a] + p.wz[a] * p.wz[a])) *
              dt;
  });
  return {r[0], r[1]};
}

}  // namespace flexdem
