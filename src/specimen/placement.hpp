#pragma once
// Random placement (spec §4.2): particles at random positions in a box, without contact-radius
// overlap between particles and with each physical sphere inside the box.
#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include "core/particles.hpp"

namespace flexdem::specimen {

/// Appends particles with the given diameters (largest first, ids 0..n-1 in that order) at random
/// positions in the box centred at the origin with sides box_m. Throws std::runtime_error when a
/// particle cannot be placed after `max_tries` attempts (the box is too full).
void place_random(const std::vector<double>& diameters_m, double shell_m,
                  const std::array<double, 3>& box_m, double density_kg_m3, std::mt19937_64& rng,
                  Particles& out, int max_tries = 100000);

}  // namespace flexdem::specimen
