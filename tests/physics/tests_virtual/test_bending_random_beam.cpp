// Bending of a small random bonded beam (spec §4 generator, spec §5 test), run end to end through
// `flexdem sweep`: the modulus does not depend on the loading speed while the run is quasi-static,
// it scales with the bond stiffness once contacts are negligible, and it stays below the affine
// (Voigt) bound. A lattice beam shows that removing the rigid-body drift does not change E.
//
// Mass scaling: the beams use test.density_scale = 10. The quasi-static modulus does not depend on
// inertia; the quasi-static indicator (kinetic/elastic energy, which does) is checked on the
// scaled run, so the check is stricter than on the unscaled beam.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "support/temp_dir.hpp"
#include "support/cli.hpp"
#include "support/small_beam.hpp"
#include "support/sweep_csv.hpp"

namespace {

namespace fs = std::filesystem;
using flexdem::testing::read_sweep_csv;
using flexdem::testing::run_flexdem;
using Rows = std::vector<std::map<std::string, std::string>>;

constexpr const char* kGenerator = flexdem::testing::kSmallRandomBeamGenerator;

// 3-point bending over L = 0.8 mm to 1.5 um, with a smooth start over the first 35 % and the
// fit over the last 60 % (at constant speed).
constexpr const char* kBend = R"(
[specimen]
source = "generate"
generator = "generator.toml"
[test]
span = "0.8 mm"
dz_max = "1.5 um"
ramp = 0.35
fit_window = [0.4, 1.0]
density_scale = 10
[output]
plots = false
[run]
record_every = 100
)";

void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

// Runs a sweep of kBend over `params` (TOML [[param]] tables) with `set`, returns its rows.
Rows sweep(const std::string& name, const std::string& set, const std::string& params,
           const std::string& bend = kBend) {
  const fs::path dir = flexdem::test::temp_dir("flexdem-random-beam-" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  write(dir / "generator.toml", kGenerator);
  write(dir / "bend.toml", bend);
  write(dir / "sweep.toml", "base = \"bend.toml\"\nset = [" + set + "]\n" + params);
  const auto r = run_flexdem("sweep " + (dir / "sweep.toml").string() + " -o " +
                             (dir / "out").string());
  EXPECT_EQ(r.status, 0) << r.output;
  return read_sweep_csv((dir / "out" / "sweep.csv").string());
}

double num(const std::map<std::string, std::string>& row, const std::string& key) {
  return std::strtod(row.at(key).c_str(), nullptr);
}

TEST(BendingRandomBeam, modulus_is_independent_of_loading_speed_while_quasi_static) {
  const Rows rows = sweep("speed", "", R"(
[[param]]
key = "test.v_load"
values = ["4 mm/s", "8 mm/s"]
)");
  ASSERT_EQ(rows.size(), 2u);
  for (const auto& r : rows) {
    ASSERT_EQ(r.at("status"), "ok");
    EXPECT_LT(num(r, "kinetic_to_elastic_max"), 0.01) << "case " << r.at("case");
    EXPECT_GT(num(r, "fit_r2"), 0.99);
    EXPECT_GT(num(r, "E_Pa"), 0.0);
    EXPECT_LT(num(r, "E_Pa"), num(r, "E_voigt_Pa"));  // Voigt bound on a random specimen
  }
  const double e1 = num(rows[0], "E_Pa"), e2 = num(rows[1], "E_Pa");
  std::printf("E(4 mm/s) = %.5g GPa, E(8 mm/s) = %.5g GPa, ratio %.5f\n", e1 * 1e-9, e2 * 1e-9,
              e2 / e1);
  EXPECT_NEAR(e2 / e1, 1.0, 0.02);
  // Both cases bent one shared specimen.
  const fs::path out = flexdem::test::temp_dir("flexdem-random-beam-speed") / "out";
  EXPECT_TRUE(fs::exists(out / "specimen01" / "specimen.state"));
  EXPECT_FALSE(fs::exists(out / "specimen02"));
}

TEST(BendingRandomBeam, doubling_kn_and_kt_doubles_E_when_contacts_are_negligible) {
  // Contacts made negligible: no Hertz force between bonded spheres, and a bond stiffness low
  // enough that the Hertz compliance of the three support contacts (in series with the beam)
  // is about 1 % of the beam's. kt follows kn through the fixed kn/kt. Damping at constant
  // loading speed adds a constant drag and leaves the slope unchanged.
  const Rows rows = sweep("stiffness", "\"contact.bonded_hertz=false\", \"damping.viscous_rate=5e4\"",
                          R"(
[[param]]
key = "bond.kn"
values = [5e13, 1e14]
)");
  ASSERT_EQ(rows.size(), 2u);
  for (const auto& r : rows) {
    ASSERT_EQ(r.at("status"), "ok");
    EXPECT_GT(num(r, "fit_r2"), 0.99);
    EXPECT_LT(num(r, "E_Pa"), num(r, "E_voigt_Pa"));
  }
  const double ratio = num(rows[1], "E_Pa") / num(rows[0], "E_Pa");
  std::printf("E(2 kn) / E(kn) = %.5f\n", ratio);
  EXPECT_NEAR(ratio, 2.0, 0.06);
  EXPECT_NEAR(num(rows[1], "kt_N_per_m3") / num(rows[0], "kt_N_per_m3"), 2.0, 1e-8);
}

TEST(BendingLatticeBeam, removing_the_rigid_drift_changes_E_by_less_than_half_a_percent) {
  // A symmetric lattice beam has no preferred drift, so it can be bent with and without the
  // removal of the mean x/y velocity and yaw rate: the removal must not change E. (On a random
  // beam the unremoved yaw grows and pollutes E; docs/bending.md gives those figures.)
  const std::string lattice = R"(
[specimen]
source = "lattice"
[lattice]
n = [61, 6, 6]
[test]
span = "1.792 mm"
dz_max = "1 um"
v_load = "10 mm/s"
density_scale = 10
[damping]
viscous_rate = 1.5e5
[output]
plots = false
[run]
record_every = 50
)";
  const Rows rows = sweep("drift", "", R"(
[[param]]
key = "test.remove_drift"
values = [true, false]
)", lattice);
  ASSERT_EQ(rows.size(), 2u);
  ASSERT_EQ(rows[0].at("status"), "ok");
  ASSERT_EQ(rows[1].at("status"), "ok");
  const double with = num(rows[0], "E_Pa"), without = num(rows[1], "E_Pa");
  std::printf("E with drift removal %.6g GPa, without %.6g GPa (%+.4f %%)\n", with * 1e-9,
              without * 1e-9, 100 * (with / without - 1));
  EXPECT_NEAR(with / without, 1.0, 0.005);
}

}  // namespace
