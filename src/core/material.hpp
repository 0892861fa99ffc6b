#pragma once
// Elastic material of particles and rigid bodies (spec §1). SI units.
#include <string>

namespace flexdem {

struct Material {
  std::string name = "alumina";
  double density_kg_m3 = 3980.0;   // rho
  double shear_modulus_Pa = 169e9; // G
  double poisson = 0.23;           // nu
  double youngs_modulus_Pa() const { return 2.0 * shear_modulus_Pa * (1.0 + poisson); }
};

/// Contact parameters for a pair of materials (spec §2): effective moduli and the damping
/// coefficient beta derived from the restitution e.
struct PairParams {
  double E_star_Pa = 0;  // 1/E* = (1-nu_i^2)/E_i + (1-nu_j^2)/E_j
  double G_star_Pa = 0;  // 1/G* = (2-nu_i)/G_i + (2-nu_j)/G_j
  double beta = 0;       // ln(e)/sqrt(ln(e)^2+pi^2), <= 0
  double friction = 0;   // Coulomb mu
  double restitution = 1;
};

PairParams make_pair_params(const Material& a, const Material& b, double restitution,
                            double friction);

}  // namespace flexdem
