#pragma once
// Force network of spec §5: the beam's length L_beam (x) cut into 45 equal subsections and its
// height (z) into 3 equal zones; each cell holds the sum of the compressive forces (bond normal
// loads -T, compression positive, plus Hertz normal forces; analysis/particle_loads.hpp) of the
// particles whose centres lie in it.
#include <array>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"

namespace flexdem {

struct ForceNetwork {
  int nx = 45, nz = 3;
  std::array<double, 3> box_m{};   // nominal [L, w, h], centred at the origin
  std::vector<double> cell_N;      // [nz][nx], zone 0 = lower, 2 = upper
  double at(int zone, int ix) const { return cell_N[static_cast<std::size_t>(zone * nx + ix)]; }
  double x_centre(int ix) const { return -0.5 * box_m[0] + (ix + 0.5) * box_m[0] / nx; }
};

ForceNetwork force_network(const Model& m, const State& s, const std::array<double, 3>& box_m,
                           int nx = 45, int nz = 3);

}  // namespace flexdem
