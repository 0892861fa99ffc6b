#include "scene/lattice.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "core/portable_math.hpp"

namespace flexdem {

void add_lattice(const LatticeSpec& s, Particles& p, std::int64_t first_id) {
  std::vector<std::array<double, 3>> basis;
  if (s.type == "simple_cubic") basis = {{0, 0, 0}};
  else if (s.type == "bcc") basis = {{0, 0, 0}, {0.5, 0.5, 0.5}};
  else if (s.type == "fcc") basis = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  else throw std::invalid_argument("unknown lattice type '" + s.type + "'");
  std::mt19937_64 rng(s.seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  // Standard normal by Marsaglia's polar method, written out with pmath::log: the standard
  // library's normal_distribution calls libm, whose results depend on the CPU.
  auto gauss = [&uni](std::mt19937_64& g) {
    double u, v, q;
    do {
      u = uni(g), v = uni(g);
      q = u * u + v * v;
    } while (q >= 1.0 || q == 0.0);
    return u * std::sqrt(-2.0 * pmath::log(q) / q);
  };
  // Sites span (n-1) cells for simple cubic so that n[k] is the number of spheres per axis.
  const double ext[3] = {static_cast<double>(s.n[0] - 1) * s.spacing_m,
                         static_cast<double>(s.n[1] - 1) * s.spacing_m,
                         static_cast<double>(s.n[2] - 1) * s.spacing_m};
  std::int64_t id = first_id;
  for (std::int64_t ix = 0; ix < s.n[0]; ++ix)
    for (std::int64_t iy = 0; iy < s.n[1]; ++iy)
      for (std::int64_t iz = 0; iz < s.n[2]; ++iz)
        for (const auto& b : basis) {
          // Keep non-primary basis sites inside the block spanned by the corner sites.
          if ((b[0] > 0 && ix == s.n[0] - 1) || (b[1] > 0 && iy == s.n[1] - 1) ||
              (b[2] > 0 && iz == s.n[2] - 1))
            continue;
          Vec3 q{(static_cast<double>(ix) + b[0]) * s.spacing_m - 0.5 * ext[0],
                 (static_cast<double>(iy) + b[1]) * s.spacing_m - 0.5 * ext[1],
                 (static_cast<double>(iz) + b[2]) * s.spacing_m - 0.5 * ext[2]};
          q += s.center;
          if (s.jitter > 0) q += Vec3{uni(rng), uni(rng), uni(rng)} * (s.jitter * s.spacing_m);
          double r = s.radius_m;
          if (s.radius_spread > 0) {
            double z;
            do z = gauss(rng);
            while (std::abs(z) > 3.0);
            r *= 1.0 + s.radius_spread * z;
          }
          p.add(id++, q, r, r + s.shell_m, s.density_kg_m3);
        }
}

}  // namespace flexdem
