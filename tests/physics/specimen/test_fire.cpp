// FIRE (specimen/fire.hpp): it relaxes an overlapping packing until no contact pushes, and its
// passes over the particles (the power and norms, the velocity mixing and the step cap) give the
// same bits on any number of threads.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "analysis/energy.hpp"
#include "core/parallel.hpp"
#include "scene/lattice.hpp"
#include "specimen/fire.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

// 12 x 12 x 11 spheres of 15 um radius at a 28.5 um spacing (each contact overlapping by 5 % of
// the radius) with a random jitter and spread radii: 1,584 particles, more than one block of
// FIRE's sums (1,024) and of the integrator (256), in a frictionless, elastic packing.
struct Cluster {
  Model m = testing::alumina_model(3e-10, 1.0, 0.0);  // the reference dt
  State s;
  Cluster() {
    LatticeSpec ls;
    ls.n = {12, 12, 11};
    ls.spacing_m = 28.5e-6;
    ls.radius_m = 15e-6;
    ls.radius_spread = 0.03;
    ls.jitter = 0.02;
    ls.seed = 7;
    add_lattice(ls, s.particles);
  }
};

struct Relaxation {
  std::uint64_t hash = 0;
  std::vector<double> fmax;  // after each iteration
};

Relaxation relax(int threads, int iterations) {
  const parallel::ScopedThreads team(threads);
  Cluster c;
  Engine e(c.m, c.s);
  Fire f(c.m, e, c.m.dt_s);
  Relaxation r;
  for (int k = 0; k < iterations; ++k) r.fmax.push_back(f.iterate());
  r.hash = state_hash(c.s);
  return r;
}

TEST(Fire, relaxes_an_overlapping_packing_until_no_contact_pushes) {
  const Relaxation r = relax(2, 6000);
  ASSERT_GT(r.fmax.front(), 1e-3) << "the packing should start overlapped";
  // Free spheres relax to a packing without overlaps: no force at all in the end.
  EXPECT_LT(r.fmax.back(), 1e-9 * r.fmax.front())
      << "after " << r.fmax.size() << " iterations, from " << r.fmax.front() << " N";
}

TEST(Fire, has_the_same_bits_on_any_number_of_threads) {
  const Relaxation one = relax(1, 400), two = relax(2, 400), three = relax(3, 400);
  EXPECT_EQ(two.fmax, one.fmax);
  EXPECT_EQ(three.fmax, one.fmax);
  EXPECT_EQ(two.hash, one.hash);
  EXPECT_EQ(three.hash, one.hash);
}

}  // namespace
}  // namespace flexdem
