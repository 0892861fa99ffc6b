#include "analysis/particle_loads.hpp"

#include <cmath>

#include "laws/hertz_mindlin.hpp"
#include "laws/bond_pair.hpp"

namespace flexdem {

std::vector<double> compressive_force(const Model& m, const State& s) {
  const Particles& p = s.particles;
  std::vector<double> out(p.size(), 0.0);
  auto dist = [&](std::uint32_t i, std::uint32_t j) {
    return std::sqrt(std::pow(p.x[j] - p.x[i], 2) + std::pow(p.y[j] - p.y[i], 2) +
                     std::pow(p.z[j] - p.z[i], 2));
  };
  s.bonds.for_each([&](const auto& b) {
    using L = typename std::decay_t<decltype(b)>::Law;
    const typename L::Context x = L::context(m, L::cache(b));
    for (std::size_t k = 0; k < b.size(); ++k) {
      if (!b.intact[k]) continue;
      const std::uint32_t i = b.i[k], j = b.j[k];
      const double fn =
          L::compressive_force_at(b.col, k, p.radius[i] + p.radius[j] - dist(i, j), x);
      out[i] += fn, out[j] += fn;
    }
  });
  const Contacts& c = s.contacts;
  const avec<double>& r = s.use_contact_radius ? p.contact_radius : p.radius;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const std::uint32_t i = c.i[k], j = c.j[k];
    const double ov = r[i] + r[j] - dist(i, j);
    if (ov <= 0) continue;
    const double Rs = r[i] * r[j] / (r[i] + r[j]);
    const double fn =
        laws::HertzMindlin::elastic_normal_force(m.pp(p.material[i], p.material[j]).E_star_Pa, Rs, ov);
    out[i] += fn, out[j] += fn;
  }
  return out;
}

}  // namespace flexdem
