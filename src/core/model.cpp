#include "core/model.hpp"

namespace flexdem {

void Model::finalize_pairs(double restitution, double friction) {
  const std::size_t nm = materials.size();
  particle_pairs.assign(nm * nm, {});
  for (std::size_t a = 0; a < nm; ++a)
    for (std::size_t b = 0; b < nm; ++b)
      particle_pairs[a * nm + b] =
          make_pair_params(materials[a], materials[b], restitution, friction);
  body_pairs.assign(bodies.size() * nm, {});
  for (std::size_t k = 0; k < bodies.size(); ++k)
    for (std::size_t m = 0; m < nm; ++m)
      body_pairs[k * nm + m] = make_pair_params(materials[bodies[k].material], materials[m],
                                                bodies[k].restitution, bodies[k].friction);
}

}  // namespace flexdem
