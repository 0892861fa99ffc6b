#pragma once
// The mutable state (MuJoCo's mjData idea): everything a step changes. Together with the Model it
// determines the next step exactly; a checkpoint is a copy of it.
#include <cstdint>
#include <vector>

#include "core/bodies.hpp"
#include "core/bond_laws.hpp"
#include "core/contacts.hpp"
#include "core/particles.hpp"

namespace flexdem {

/// Energy bookkeeping [J]. Kinetic and elastic terms are evaluated on demand (observers);
/// dissipated and body work are integrated every step.
struct Energy {
  double kinetic_translational = 0;
  double kinetic_rotational = 0;
  double bond_elastic = 0;
  double contact_elastic = 0;
  double dissipated = 0;   // damping, friction slip and viscous damping, integrated
  double body_work = 0;    // work done on the particles by prescribed bodies and particles
  /// Elastic energy the bond springs held when they broke (spec §8), integrated: it leaves the
  /// system with the bond. The balance is total() + dissipated + fracture = body_work + E(0).
  double fracture = 0;
  double total() const {
    return kinetic_translational + kinetic_rotational + bond_elastic + contact_elastic;
  }
};

struct State {
  Particles particles;
  BondSet bonds;                  // one table per registered bond law (core/bond_laws.hpp)
  Contacts contacts;              // Verlet candidate pairs with tangential history
  std::vector<BodyState> bodies;  // [n_bodies], matches Model::bodies
  std::int64_t step = 0;
  double time_s = 0;
  /// Contacts between particles use contact radii (generation with shells) when true, physical
  /// radii when false (spec §1, §4.5). Walls and bodies always use physical radii.
  bool use_contact_radius = false;
  Energy energy;
};

}  // namespace flexdem
