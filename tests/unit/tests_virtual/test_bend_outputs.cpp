// The files a bending run writes as it goes (tests_virtual/bend_outputs.hpp): a sync records their
// sizes, and a resumed run cuts them back to those sizes and appends, so what was written after
// the checkpoint is not there twice.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "io/checkpoint.hpp"
#include "support/temp_dir.hpp"
#include "tests_virtual/bend_outputs.hpp"

namespace flexdem::bending {
namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(BendOutputs, a_resumed_run_cuts_its_files_back_to_the_checkpoint_and_appends) {
  const auto dir = test::temp_dir("bend_outputs");
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::vector<std::string> cols = {"time_s", "dz_m"};
  BondBreak b{};
  RunState run;
  std::string at_checkpoint;
  {
    BendOutputs out(dir.string(), cols, true, run, nullptr);
    out.row({1, 2});
    out.breaks({b});
    out.sync();  // the checkpoint
    at_checkpoint = slurp(dir / "force_displacement.csv");
    out.row({3, 4});  // after it: lost with the process
    out.breaks({b, b});
    out.close();
  }
  EXPECT_GT(run.csv_bytes, 0);
  EXPECT_GT(run.net_bytes, 0);  // the force network's header
  const std::int64_t breaks_at_checkpoint = run.breaks_bytes;
  io::CheckpointWriter w;
  w.put_scalar("bend.breaks_bytes", run.breaks_bytes);
  const io::CheckpointReader r = io::CheckpointReader::parse(w.bytes(), "mem");
  {
    BendOutputs out(dir.string(), cols, true, run, &r);
    out.row({5, 6});
    out.close();
  }
  const std::string csv = slurp(dir / "force_displacement.csv");
  EXPECT_EQ(csv.substr(0, at_checkpoint.size()), at_checkpoint);
  EXPECT_EQ(csv.find("3,4"), std::string::npos);
  EXPECT_NE(csv.find("5"), std::string::npos);
  EXPECT_EQ(static_cast<std::int64_t>(std::filesystem::file_size(dir / "breaks.csv")),
            breaks_at_checkpoint);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace flexdem::bending
