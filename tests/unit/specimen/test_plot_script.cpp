// scripts/plot_specimen.py: reads a specimen state file written by flexdem and writes the three
// figures; a missing or malformed state file gives a non-zero exit.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "io/state_file.hpp"
#include "scene/lattice.hpp"
#include "support/script_test.hpp"

namespace flexdem {
namespace {

namespace fs = std::filesystem;

class PlotSpecimenScript : public testing::ScriptTest {
 protected:
  PlotSpecimenScript() : ScriptTest("plot_specimen.py") {}
};

TEST_F(PlotSpecimenScript, writes_the_three_figures_for_a_small_specimen) {
  io::StateFile st;
  LatticeSpec s;  // a small beam-like block with polydisperse, jittered spheres
  s.type = "fcc";
  s.n = {20, 3, 3};
  s.spacing_m = 45e-6;
  s.radius_m = 15e-6;
  s.radius_spread = 0.1;
  s.jitter = 0.05;
  s.center = {450e-6, 60e-6, 60e-6};
  add_lattice(s, st.particles);
  st.meta["box_m"] = "9e-4 1.2e-4 1.2e-4";
  io::write_state((dir_ / "specimen.state").string(), st);
  std::ofstream((dir_ / "summary.json").string()) << "{\"n_particles\": " << st.particles.size()
                                                  << "}\n";

  ASSERT_EQ(run_script(), 0) << err();
  expect_figures({"psd.png", "diameter_vs_z.png", "diameter_vs_x.png"});
}

TEST_F(PlotSpecimenScript, missing_state_file_exits_nonzero_with_a_message) {
  expect_failure("specimen.state: missing");
}

TEST_F(PlotSpecimenScript, malformed_state_file_exits_nonzero_naming_the_line) {
  std::ofstream((dir_ / "specimen.state").string())
      << "flexdem-state 1\ntime_s 0\nstep 0\nuse_contact_radius 0\nparticles 2\n"
         "id x y z vx vy vz wx wy wz qw qx qy qz radius contact_radius inv_mass inv_inertia "
         "material motion\n"
         "1 0 0 0 0 0 0 0 0 0 1 0 0 0 1.5e-5 1.5e-5 1 1 0 0\n"
         "2 0 0 0.5x 0 0 0 0 0 0 1 0 0 0 1.5e-5 1.5e-5 1 1 0 0\n"
         "bonds 0\n"
         "id_i id_j law kn kt rb hertz_k intact tension fsx fsy fsz mn msx msy msz nx ny nz\n"
         "end\n";
  expect_failure("specimen.state:8: malformed number");
  EXPECT_FALSE(fs::exists(dir_ / "psd.png"));
}

TEST_F(PlotSpecimenScript, not_a_state_file_exits_nonzero) {
  std::ofstream((dir_ / "specimen.state").string()) << "hello\n";
  expect_failure("not a flexdem state file");
}

}  // namespace
}  // namespace flexdem
