// scripts/plot_specimen.py: reads a specimen state file written by flexdem and writes the three
// figures; a missing or malformed state file gives a non-zero exit.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "io/state_file.hpp"
#include "scene/lattice.hpp"

namespace flexdem {
namespace {

namespace fs = std::filesystem;

class PlotSpecimenScript : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("flexdem_plot_") + info->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  /// Runs the script on dir_ (stderr to a file) and returns its exit status, -1 if not run.
  int run_script() {
    const std::string cmd = "/usr/bin/python3 " FLEXDEM_SOURCE_DIR "/scripts/plot_specimen.py '" +
                            dir_.string() + "' >'" + (dir_ / "out.txt").string() + "' 2>'" +
                            (dir_ / "err.txt").string() + "'";
    const int status = std::system(cmd.c_str());
    if (status == -1 || !WIFEXITED(status)) return -1;
    return WEXITSTATUS(status);
  }
  std::string err() const {
    std::ifstream in(dir_ / "err.txt");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  fs::path dir_;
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
  for (const char* f : {"psd.png", "diameter_vs_z.png", "diameter_vs_x.png"}) {
    const fs::path png = dir_ / f;
    ASSERT_TRUE(fs::exists(png)) << png;
    EXPECT_GT(fs::file_size(png), 1000u) << png;
  }
}

TEST_F(PlotSpecimenScript, missing_state_file_exits_nonzero_with_a_message) {
  EXPECT_EQ(run_script(), 1);
  EXPECT_NE(err().find("specimen.state: missing"), std::string::npos) << err();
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
  EXPECT_EQ(run_script(), 1);
  EXPECT_NE(err().find("specimen.state:8: malformed number"), std::string::npos) << err();
  EXPECT_FALSE(fs::exists(dir_ / "psd.png"));
}

TEST_F(PlotSpecimenScript, not_a_state_file_exits_nonzero) {
  std::ofstream((dir_ / "specimen.state").string()) << "hello\n";
  EXPECT_EQ(run_script(), 1);
  EXPECT_NE(err().find("not a flexdem state file"), std::string::npos) << err();
}

}  // namespace
}  // namespace flexdem
