#include "scene/bonding.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "neighbor/verlet_list.hpp"
#include "laws/parallel_bond.hpp"

namespace flexdem {

double gap_for_bond_count(const Particles& p, std::size_t target, double max_gap_m) {
  Contacts cand;
  verlet_rebuild(p, Partners{}, max_gap_m, false, cand);
  std::vector<double> gaps;
  gaps.reserve(cand.size());
  for (std::size_t k = 0; k < cand.size(); ++k) {
    const std::uint32_t i = cand.i[k], j = cand.j[k];
    const double g = norm(p.pos(j) - p.pos(i)) - p.radius[i] - p.radius[j];
    if (g <= max_gap_m) gaps.push_back(g);
  }
  if (target == 0 || gaps.size() < target)
    throw std::invalid_argument("only " + std::to_string(gaps.size()) +
                                " pairs lie within the largest searched gap");
  std::nth_element(gaps.begin(), gaps.begin() + static_cast<std::ptrdiff_t>(target - 1),
                   gaps.end());
  return gaps[target - 1];
}

std::size_t create_bonds(const Model& m, State& s, const BondSpec& spec) {
  Particles& p = s.particles;
  // Candidate pairs closer than the widest criterion: the Verlet search with skin = reach finds
  // every pair with |x_j - x_i| < r_i + r_j + reach (physical radii).
  double reach = 0;
  if (spec.rule == "gap") {
    reach = spec.max_gap_m;
  } else {
    for (std::size_t a = 0; a < p.size(); ++a)
      reach = std::max(reach, 2.0 * (p.contact_radius[a] - p.radius[a]));
  }
  Contacts cand;
  verlet_rebuild(p, Partners{}, reach * (1 + 1e-12) + 1e-15, false, cand);
  s.bonds.clear();
  Bonds& bonds = s.bonds.parallel();
  for (std::size_t k = 0; k < cand.size(); ++k) {
    const std::uint32_t i = cand.i[k], j = cand.j[k];
    const Vec3 d = p.pos(j) - p.pos(i);
    const double dist = norm(d);
    const bool take = spec.rule == "gap"
                          ? dist - p.radius[i] - p.radius[j] <= spec.max_gap_m
                          : p.contact_radius[i] + p.contact_radius[j] - dist >= 0.0;
    if (!take) continue;
    const PairParams& pp = m.pp(p.material[i], p.material[j]);
    const double Rs = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
    const Vec3 n = d / dist;
    bonds.add(p.id[i], p.id[j], i, j, spec.kn_N_m3, spec.kt_N_m3, spec.radius_m,
                laws::ParallelBond::hertz_coefficient(pp.E_star_Pa, Rs), n.x, n.y, n.z);
  }
  bonds.sort_by_ids();
  return bonds.size();
}

}  // namespace flexdem
