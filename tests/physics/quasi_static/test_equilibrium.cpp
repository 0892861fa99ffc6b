// Equilibrium (spec §9): after the last increment of a static bending run on a small random
// bonded beam, every particle's net force and moment, evaluated independently by the explicit
// engine's force stages, is below the Newton tolerance times the support force, once the loads of
// the drift constraints (their rigid resultant spread over the particles by mass and inertia,
// quasi_static/newton.hpp, with the modes at the final positions) are taken out.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "io/state_file.hpp"
#include "quasi_static/newton.hpp"
#include "step/engine.hpp"
#include "support/cli.hpp"
#include "support/small_beam.hpp"
#include "support/scenes.hpp"
#include "support/temp_dir.hpp"
#include "tests_virtual/bending.hpp"
#include "tests_virtual/bending_static.hpp"

namespace flexdem {
namespace {

namespace fs = std::filesystem;

constexpr const char* kGenerator = testing::kSmallRandomBeamGenerator;

TEST(QuasiStaticEquilibrium, every_particle_is_in_equilibrium_after_the_last_increment) {
  const fs::path dir = flexdem::test::temp_dir("flexdem-static-equilibrium");
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "gen.toml") << kGenerator;
  const auto g = flexdem::testing::run_flexdem("generate " + (dir / "gen.toml").string() + " -o " +
                                               (dir / "spec").string());
  ASSERT_EQ(g.status, 0) << g.output;
  io::StateFile f = io::read_state((dir / "spec" / "specimen.state").string());
  Model m = testing::alumina_model(0.0);
  State s;
  s.particles = std::move(f.particles);
  s.bonds = std::move(f.bonds);
  bending::Spec spec;
  spec.span_m = 0.8e-3;
  spec.dz_max_m = 1.5e-6;
  bending::add_supports(spec, m, s);
  m.finalize_pairs(0.9, 0.0);
  bending::StaticSpec ss;
  ss.fit_window = {0.4, 1.0};
  ss.increments = 4;
  bending::Progress pr;
  double f_support = 0;
  const bending::StaticStats st = bending::run_static(
      spec, ss, m, s, pr, [&](const bending::Record& r) { f_support = r.f_upper_N; });
  ASSERT_GT(f_support, 0.0);
  EXPECT_LE(st.residual_rel, ss.solve.tolerance);

  // The explicit engine evaluates the forces of the final state (no step taken).
  Engine e(m, s);
  const Particles& p = s.particles;
  std::vector<double> load(6 * p.size());
  for (std::size_t a = 0; a < p.size(); ++a) {
    load[6 * a] = p.fx[a], load[6 * a + 1] = p.fy[a], load[6 * a + 2] = p.fz[a];
    load[6 * a + 3] = p.tx[a], load[6 * a + 4] = p.ty[a], load[6 * a + 5] = p.tz[a];
  }
  const quasi_static::DriftModes drift(p, {});
  drift.project_load(load);
  double r_mean = 0;
  for (double r : p.radius) r_mean += r / static_cast<double>(p.size());
  double worst = 0;
  for (std::size_t a = 0; a < p.size(); ++a) {
    const double* l = &load[6 * a];
    const double v = std::max(std::hypot(l[0], l[1], l[2]), std::hypot(l[3], l[4], l[5]) / r_mean);
    worst = std::max(worst, v);
  }
  std::printf("%zu particles, support force %.4g N, largest residual %.3g N (%.3g of it), %d "
              "Newton iterations\n",
              p.size(), f_support, worst, worst / f_support, st.newton_iterations);
  // The support force the test measures against is the mean of the lower and upper totals,
  // which are equal at equilibrium.
  EXPECT_LT(worst, 2 * ss.solve.tolerance * f_support);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace flexdem
