#pragma once
// The immutable model (MuJoCo's mjModel idea): everything a step reads but never writes.
#include <cstdint>
#include <vector>

#include "core/bodies.hpp"
#include "core/material.hpp"

namespace flexdem {

struct Model {
  std::vector<Material> materials;        // [n_materials]
  // Pair parameters between particles, [n_materials * n_materials], row-major.
  std::vector<PairParams> particle_pairs;
  std::vector<BodyShape> bodies;          // [n_bodies]
  // Pair parameters of body b against particle material m, [n_bodies * n_materials].
  std::vector<PairParams> body_pairs;

  double dt_s = 0;                        // time step
  double viscous_damping_per_s = 0;       // mass-proportional damping rate gamma [1/s]; 0 = off
  // Local non-viscous damping coefficient alpha [-] (Cundall 1987; Potyondy & Cundall 2004, the
  // PFC default 0.7): each component of a free particle's force and torque loses alpha times its
  // magnitude against the velocity, F_k -= alpha |F_k| sign(v_k). 0 = off.
  double local_damping = 0;
  double neighbor_skin_m = 0;             // Verlet skin; rebuild when max displacement > skin/2
  double max_step_displacement_frac = 0.1; // a particle moving > this * radius in one step is a
                                           // blow-up (reported, run stops)
  bool bond_hertz = true;  // elastic Hertz normal force between bonded pairs while overlapping
  // Specimen generation only (0 = off): while contacts use contact radii, the physical cores of a
  // pair also repel with an elastic Hertz force of this effective modulus E* [Pa], so that soft
  // shells cannot be squeezed through to deep core overlaps (docs/generator.md).
  double core_repulsion_E_star_Pa = 0;
  // Specimen generation only: while contacts use contact radii, the rigid bodies (the walls) act
  // on the contact radii too, instead of the physical radii (generation.walls = "contact").
  bool bodies_on_contact_radius = false;

  const PairParams& pp(std::uint16_t a, std::uint16_t b) const {
    return particle_pairs[a * materials.size() + b];
  }
  const PairParams& bp(std::size_t body, std::uint16_t m) const {
    return body_pairs[body * materials.size() + m];
  }
  /// Fills particle_pairs and body_pairs from the materials, one restitution and friction for
  /// particle pairs; bodies use their own restitution and friction.
  void finalize_pairs(double restitution, double friction);
};

}  // namespace flexdem
