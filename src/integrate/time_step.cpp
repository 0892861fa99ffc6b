#include "integrate/time_step.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "bodies/body_contacts.hpp"
#include "laws/hertz_mindlin.hpp"
#include "laws/bond_pair.hpp"

namespace flexdem {

TimeStepEstimate estimate_time_step(const Model& m, const State& s, double safety,
                                    double overlap_ref_frac) {
  const Particles& p = s.particles;
  const std::size_t n = p.size();
  std::vector<double> row_t(n, 0.0), row_r(n, 0.0), row_c(n, 0.0), row_b(n, 0.0);
  s.bonds.for_each([&](const auto& b) {
    using L = typename std::decay_t<decltype(b)>::Law;
    for (std::size_t k = 0; k < b.size(); ++k) {
      if (!b.intact[k]) continue;
      const std::uint32_t i = b.i[k], j = b.j[k];
      // The law's springs (normal, shear [N/m]; bending, twisting [N m/rad]) and arms.
      const laws::PairSprings sp = L::springs_at(b.col, k);
      const double knA = sp.normal, ktA = sp.shear;
      const double kmax = std::max(knA, ktA);
      const double dist = std::sqrt(std::pow(p.x[j] - p.x[i], 2) + std::pow(p.y[j] - p.y[i], 2) +
                                    std::pow(p.z[j] - p.z[i], 2));
      double li, lj;
      laws::bond_arms(dist, p.radius[i], p.radius[j], li, lj);
      const double rot_self_i = ktA * li * li + sp.bend + sp.twist;
      const double rot_self_j = ktA * lj * lj + sp.bend + sp.twist;
      const double rot_cross = ktA * li * lj + sp.bend + sp.twist;
      const double mi = p.mass(i), mj = p.mass(j), Ii = p.inertia(i), Ij = p.inertia(j);
      row_t[i] += kmax * (1 / mi + 1 / std::sqrt(mi * mj)) + ktA * (li / std::sqrt(mi * Ii) +
                                                                     lj / std::sqrt(mi * Ij));
      row_t[j] += kmax * (1 / mj + 1 / std::sqrt(mi * mj)) + ktA * (lj / std::sqrt(mj * Ij) +
                                                                     li / std::sqrt(mj * Ii));
      row_r[i] += rot_self_i / Ii + rot_cross / std::sqrt(Ii * Ij) +
                  ktA * li * (1 / std::sqrt(Ii * mi) + 1 / std::sqrt(Ii * mj));
      row_r[j] += rot_self_j / Ij + rot_cross / std::sqrt(Ii * Ij) +
                  ktA * lj * (1 / std::sqrt(Ij * mj) + 1 / std::sqrt(Ij * mi));
    }
  });
  // Hertz contacts between particles: normal and tangential stiffness at the reference overlap.
  const avec<double>& r = s.use_contact_radius ? p.contact_radius : p.radius;
  const Contacts& c = s.contacts;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const std::uint32_t i = c.i[k], j = c.j[k];
    const double dist = std::sqrt(std::pow(p.x[j] - p.x[i], 2) + std::pow(p.y[j] - p.y[i], 2) +
                                  std::pow(p.z[j] - p.z[i], 2));
    const double ov = std::max(r[i] + r[j] - dist, overlap_ref_frac * std::min(r[i], r[j]));
    const PairParams& pp = m.pp(p.material[i], p.material[j]);
    const double Rs = r[i] * r[j] / (r[i] + r[j]);
    const double S = std::max(laws::HertzMindlin::normal_stiffness(pp.E_star_Pa, Rs, ov),
                              pp.friction > 0
                                  ? laws::HertzMindlin::tangential_stiffness(pp.G_star_Pa, Rs, ov)
                                  : 0.0);
    const double mi = p.mass(i), mj = p.mass(j);
    row_c[i] += S * (1 / mi + 1 / std::sqrt(mi * mj));
    row_c[j] += S * (1 / mj + 1 / std::sqrt(mi * mj));
  }
  // Bodies: one contact against an immovable body, at the reference overlap or the current one
  // where that is deeper (a generation's walls can be deep in a sphere).
  const avec<double>& body_radius = body_contact_radii(m, s);
  for (std::size_t q = 0; q < m.bodies.size(); ++q) {
    const BodyShape& sh = m.bodies[q];
    for (std::size_t a = 0; a < n; ++a) {
      const double now = q < s.bodies.size() ? body_overlap(sh, s.bodies[q], p.x[a], p.y[a],
                                                            p.z[a], body_radius[a])
                                             : 0.0;
      const double ov = std::max(overlap_ref_frac * p.radius[a], now);
      const double Re = sh.kind == BodyKind::cylinder
                            ? std::sqrt(p.radius[a] / (1 / p.radius[a] + 1 / sh.radius_m))
                            : p.radius[a];
      const double S = laws::HertzBody::normal_stiffness(m.bp(q, p.material[a]).E_star_Pa, Re, ov);
      row_b[a] = std::max(row_b[a], S / p.mass(a));
    }
  }
  auto step_of = [](const std::vector<double>& row) {
    const double w2 = row.empty() ? 0.0 : *std::max_element(row.begin(), row.end());
    return w2 > 0 ? 2.0 / std::sqrt(w2) : std::numeric_limits<double>::infinity();
  };
  TimeStepEstimate e;
  e.bond_translational_s = step_of(row_t);
  e.bond_rotational_s = step_of(row_r);
  e.contact_s = step_of(row_c);
  e.body_s = step_of(row_b);
  // The modes act together: the translational rows add (Gershgorin on the summed stiffness).
  std::vector<double> row_all(n);
  for (std::size_t a = 0; a < n; ++a) row_all[a] = row_t[a] + row_c[a] + row_b[a];
  const double trans = step_of(row_all);
  e.critical_s = std::min(trans, e.bond_rotational_s);
  const double modes[4] = {e.bond_translational_s, e.bond_rotational_s, e.contact_s, e.body_s};
  const char* names[4] = {"bond translation", "bond rotation", "particle contacts",
                          "support contacts"};
  e.limiting = names[std::min_element(modes, modes + 4) - modes];
  e.safety = safety;
  e.dt_s = safety * e.critical_s;
  return e;
}

}  // namespace flexdem
