// Commands that run on one process refuse a launch of several MPI ranks (app/mpi_launch.hpp):
// each rank would run the whole command into the same output directory. The launch is faked by
// the variables mpirun sets (Open MPI's OMPI_COMM_WORLD_SIZE and _RANK), which these commands
// read before anything starts MPI.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "support/cli.hpp"
#include "support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;

// This process's environment as `mpirun -n size` gives it to rank `rank`, while it lives.
struct FakeLaunch {
  FakeLaunch(int size, int rank) {
    setenv("OMPI_COMM_WORLD_SIZE", std::to_string(size).c_str(), 1);
    setenv("OMPI_COMM_WORLD_RANK", std::to_string(rank).c_str(), 1);
  }
  ~FakeLaunch() {
    unsetenv("OMPI_COMM_WORLD_SIZE");
    unsetenv("OMPI_COMM_WORLD_RANK");
  }
  FakeLaunch(const FakeLaunch&) = delete;
  FakeLaunch& operator=(const FakeLaunch&) = delete;
};

class MpiLaunch : public ::testing::Test {
 protected:
  fs::path dir;
  void SetUp() override {
    dir = flexdem::test::temp_dir("flexdem-mpi-launch-" +
                                  std::string(::testing::UnitTest::GetInstance()
                                                  ->current_test_info()
                                                  ->name()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    std::ofstream(dir / "bend.toml") << "[specimen]\nsource = \"lattice\"\n[test]\nspan = \"0.8 mm\"\n";
  }
  void TearDown() override { fs::remove_all(dir); }
};

TEST_F(MpiLaunch, an_explicit_bend_on_two_ranks_is_refused_on_rank_0_with_what_runs_distributed) {
  flexdem::testing::CliResult r;
  {
    const FakeLaunch launch(2, 0);
    r = flexdem::testing::run_flexdem("bend " + (dir / "bend.toml").string() + " -o " +
                                      (dir / "out").string());
  }
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("flexdem bend with test.solver = \"explicit\" runs on one process"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("one of 2 MPI ranks"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("test.solver = \"static\""), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out")) << "nothing is written";
}

TEST_F(MpiLaunch, the_other_ranks_exit_without_a_word_so_the_message_is_printed_once) {
  flexdem::testing::CliResult r;
  {
    const FakeLaunch launch(2, 1);
    r = flexdem::testing::run_flexdem("bend " + (dir / "bend.toml").string() + " -o " +
                                      (dir / "out").string());
  }
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_EQ(r.output.find("MPI ranks"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST_F(MpiLaunch, generate_on_two_ranks_is_refused_and_one_rank_is_no_launch) {
  std::ofstream(dir / "gen.toml") << "bad = 1\n";  // never read: the launch is refused first
  {
    const FakeLaunch launch(2, 0);
    const auto r = flexdem::testing::run_flexdem("generate " + (dir / "gen.toml").string() + " -o " +
                                                 (dir / "gen").string());
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("flexdem generate runs on one process"), std::string::npos) << r.output;
  }
  {
    // `mpirun -n 1` is one process like any other: the command goes on (and fails on the bad
    // config instead).
    const FakeLaunch launch(1, 0);
    const auto r = flexdem::testing::run_flexdem("generate " + (dir / "gen.toml").string() + " -o " +
                                                 (dir / "gen").string());
    EXPECT_EQ(r.output.find("MPI ranks"), std::string::npos) << r.output;
    EXPECT_NE(r.status, 0) << r.output;
  }
}

}  // namespace
