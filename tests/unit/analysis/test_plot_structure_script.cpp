// scripts/plot_structure.py: reads the structure.json that analysis/structure.hpp writes and draws
// the three figures; a missing or malformed file gives exit status 1 and a message.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "analysis/structure.hpp"
#include "scene/bonding.hpp"
#include "scene/lattice.hpp"
#include "support/scenes.hpp"
#include "support/script_test.hpp"

namespace flexdem {
namespace {

class PlotStructureScript : public testing::ScriptTest {
 protected:
  PlotStructureScript() : ScriptTest("plot_structure.py") {}
};

TEST_F(PlotStructureScript, writes_the_three_figures_from_the_structure_of_a_jittered_fcc_block) {
  State s;
  // 45 um cells of spheres of 15 um +- 5 %, jittered by 3 % of a cell.
  add_lattice({.type = "fcc", .n = {14, 8, 8}, .spacing_m = 45e-6, .radius_m = 15e-6,
               .radius_spread = 0.05, .jitter = 0.03},
              s.particles);
  BondSpec bs;
  bs.rule = "gap";
  bs.max_gap_m = 6e-6;
  ASSERT_GT(create_bonds(testing::alumina_model(1e-9), s, bs), 100u);
  const std::array<double, 3> box{13 * 45e-6 + 40e-6, 7 * 45e-6 + 40e-6, 7 * 45e-6 + 40e-6};
  const Structure st = structure(s.particles, s.bonds.parallel(), box);
  ASSERT_GT(st.rdf.n_centres, 0);
  std::ofstream(dir_ / "structure.json") << structure_json(st);

  ASSERT_EQ(run_script(), 0) << err();
  expect_figures({"density_profile.png", "rdf.png", "bond_gaps.png"});
}

TEST_F(PlotStructureScript, missing_file_exits_nonzero_with_a_message) {
  expect_failure("structure.json: missing");
}

TEST_F(PlotStructureScript, malformed_file_exits_nonzero_naming_the_key) {
  std::ofstream(dir_ / "structure.json") << "{\"d50_3_m\": 3e-5, \"box_m\": [1, 2]}\n";
  expect_failure("'box_m' has 2 entries, expected 3");
  std::ofstream(dir_ / "structure.json") << "{\"d50_3_m\": 3e-5,";
  expect_failure("not valid JSON");
  EXPECT_FALSE(std::filesystem::exists(dir_ / "rdf.png"));
}

}  // namespace
}  // namespace flexdem
