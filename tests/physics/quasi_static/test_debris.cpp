// Debris in the static solve (quasi_static/newton.cpp, loose_particles): a particle whose every
// bond has broken is held by no spring of its own. The constraints on the beam's rigid modes
// spread their reactions over the particles as a rigid acceleration would (drift_modes.hpp); a
// share on such a particle has nothing to balance it, and Newton stalled above its tolerance
// (the pop-out of a surface grain in a fracture stopped the run). Left out of the modes, with a
// soft ground stiffness in the tangent, it leaves the beam around it to come to equilibrium.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "support/failure_lattice.hpp"
#include "tests_virtual/bending_static.hpp"

namespace flexdem {
namespace {

using Beam = testing::FailureLattice;

struct Bent {
  double slope_N_per_m = 0;  // F/dz at the last increment
  double residual_rel = 0;
  Vec3 debris_moved{};       // the stripped particle's displacement
};

/// The lattice beam bent to 1.2 um in 6 increments, with every bond of the bottom-layer
/// particle nearest mid-span broken first when `strip`.
Bent bend(bool strip) {
  Beam beam(1.2e-6);
  State& s = beam.s;
  // The beam shifted along x by a third of a sphere against its supports: the cylinders then
  // touch it off their lowest lines, the reactions' x and yaw parts do not cancel, and the rigid
  // modes' constraints carry a reaction to spread.
  for (std::size_t a = 0; a < s.particles.size(); ++a) s.particles.x[a] += Beam::kD / 3;
  std::size_t debris = 0;
  double best = std::numeric_limits<double>::infinity(), zmin = best;
  for (std::size_t a = 0; a < s.particles.size(); ++a) zmin = std::min(zmin, s.particles.z[a]);
  for (std::size_t a = 0; a < s.particles.size(); ++a)
    if (s.particles.z[a] < zmin + 1e-9 && std::fabs(s.particles.x[a] - Beam::kD / 3) < best)
      best = std::fabs(s.particles.x[a] - Beam::kD / 3), debris = a;
  const Vec3 x0 = s.particles.pos(debris);
  if (strip) {
    auto& t = s.bonds.parallel();
    int n = 0;
    for (std::size_t b = 0; b < t.size(); ++b)
      if (t.i[b] == debris || t.j[b] == debris) t.intact[b] = 0, ++n;
    EXPECT_GE(n, 3) << "a bottom-layer particle has its neighbours in x, y and above";
  }
  bending::StaticSpec ss;
  ss.increments = 6;
  ss.fit_window = {0.0, 1.0};
  bending::Progress pr;
  double f = 0, dz = 0;
  const bending::StaticStats st =
      bending::run_static(beam.spec, ss, beam.m, s, pr, [&](const bending::Record& r) {
        f = r.f_upper_N, dz = r.dz_m;
      });
  Bent out;
  out.slope_N_per_m = f / dz;
  out.residual_rel = st.residual_rel;
  out.debris_moved = s.particles.pos(debris) - x0;
  return out;
}

TEST(Debris, a_particle_stripped_of_its_bonds_leaves_the_beam_to_come_to_equilibrium) {
  const Bent intact = bend(false);
  const Bent stripped = bend(true);
  // Converged to the solver's tolerance (test.tolerance, 1e-8 of the support force).
  EXPECT_LE(stripped.residual_rel, 1e-8);
  // One of the six bottom fibres cut at mid-span, where the moment is largest: the beam a
  // little softer (the bottom layer carries about a third of the bending stiffness of 6 layers,
  // a sixth of it lost over a length of about one sphere).
  EXPECT_LT(stripped.slope_N_per_m, intact.slope_N_per_m);
  EXPECT_GT(stripped.slope_N_per_m, 0.97 * intact.slope_N_per_m);
  // Nothing touches it (the lattice's 2 um gaps) and no force acts on it: its place is not
  // determined, but the steps do not fling it out of the beam (it moves less than the beam's
  // deflection, 1.2 um).
  EXPECT_LT(norm(stripped.debris_moved), 1.2e-6);
}

}  // namespace
}  // namespace flexdem
