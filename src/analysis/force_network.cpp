#include "analysis/force_network.hpp"

#include <algorithm>
#include <cmath>

#include "analysis/particle_loads.hpp"

namespace flexdem {

ForceNetwork force_network(const Model& m, const State& s, const std::array<double, 3>& box,
                           int nx, int nz) {
  ForceNetwork fn;
  fn.nx = nx, fn.nz = nz, fn.box_m = box;
  fn.cell_N.assign(static_cast<std::size_t>(nx * nz), 0.0);
  const std::vector<double> fc = compressive_force(m, s);
  const Particles& p = s.particles;
  for (std::size_t a = 0; a < p.size(); ++a) {
    // Centres on the outer faces (or a hair outside the nominal box) go to the edge cells.
    const int ix = std::clamp(static_cast<int>(std::floor((p.x[a] / box[0] + 0.5) * nx)), 0, nx - 1);
    const int iz = std::clamp(static_cast<int>(std::floor((p.z[a] / box[2] + 0.5) * nz)), 0, nz - 1);
    fn.cell_N[static_cast<std::size_t>(iz * nx + ix)] += fc[a];
  }
  return fn;
}

}  // namespace flexdem
