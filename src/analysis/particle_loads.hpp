#pragma once
// Per-particle compressive force (spec §5 "Force network"): the sum of the normal loads of the
// particle's bonds (-T, compression positive) plus its elastic Hertz normal contact forces
// (bonded-pair Hertz and unbonded contacts). Units N, shape [n_particles] in storage order.
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"

namespace flexdem {

std::vector<double> compressive_force(const Model& m, const State& s);

}  // namespace flexdem
