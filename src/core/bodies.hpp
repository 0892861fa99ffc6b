#pragma once
// Analytic rigid bodies (spec §2 "Particle–support contact", §5 supports). The shape is part of the
// immutable Model; position, velocity and the reaction are State.
#include <cstdint>
#include <string>
#include <vector>

#include "core/vec3.hpp"

namespace flexdem {

enum class BodyKind : std::uint8_t { cylinder, plane };

/// Immutable description of a rigid body.
struct BodyShape {
  std::string name;
  BodyKind kind = BodyKind::cylinder;
  // cylinder: axis along y through the body position, radius [m], length along y [m], centred.
  double radius_m = 0;
  double length_m = 0;
  // plane: unit normal pointing into the half-space where particles live.
  Vec3 normal{0, 0, 1};
  std::uint16_t material = 0;
  double friction = 0;     // Coulomb mu against particles (0: frictionless, the default)
  double restitution = 1;  // e for particle–body contacts
};

/// Mutable state of a rigid body; force and torque are totals of the last step, acting on the body,
/// torque taken about the body position.
struct BodyState {
  Vec3 position;   // cylinder: a point on its axis (its centre); plane: a point on it [m]
  Vec3 velocity;   // prescribed velocity [m/s]
  Vec3 force;      // [N]
  Vec3 torque;     // [N m]
  double work_J = 0; // work done by the body on the particles, integrated over time
};

}  // namespace flexdem
