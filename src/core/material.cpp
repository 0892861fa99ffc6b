#include "core/material.hpp"

#include <cmath>
#include <numbers>

#include "core/portable_math.hpp"

namespace flexdem {

PairParams make_pair_params(const Material& a, const Material& b, double restitution,
                            double friction) {
  PairParams p;
  const double Ea = a.youngs_modulus_Pa(), Eb = b.youngs_modulus_Pa();
  // spec §2, effective quantities.
  p.E_star_Pa = 1.0 / ((1 - a.poisson * a.poisson) / Ea + (1 - b.poisson * b.poisson) / Eb);
  p.G_star_Pa = 1.0 / ((2 - a.poisson) / a.shear_modulus_Pa + (2 - b.poisson) / b.shear_modulus_Pa);
  // spec §2, damping from e: beta = ln e / sqrt(ln^2 e + pi^2); e = 1 gives beta = 0.
  const double le = pmath::log(restitution);
  p.beta = le / std::sqrt(le * le + std::numbers::pi * std::numbers::pi);
  p.friction = friction;
  p.restitution = restitution;
  return p;
}

}  // namespace flexdem
