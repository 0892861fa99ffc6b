// The checks a generation (specimen/generation.hpp) makes of what it drew before any work, each
// an InputError naming the config's file and the key.
#include <gtest/gtest.h>

#include <string>

#include "core/errors.hpp"
#include "specimen/generation.hpp"

namespace flexdem::specimen {
namespace {

GenerationSpec small() {
  GenerationSpec g;
  g.source_name = "gen.toml";
  g.n = 300;
  g.box_m = {0.5e-3, 0.2e-3, 0.2e-3};
  return g;
}

std::string error_of(const GenerationSpec& g) {
  Generation gen(g, "unused", std::chrono::steady_clock::now());
  try {
    gen.draw();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Generation, draws_the_sizes_and_checks_them_against_the_box) {
  Generation gen(small(), "unused", std::chrono::steady_clock::now());
  gen.draw();
  EXPECT_EQ(gen.diameters().size(), 300u);
  EXPECT_NEAR(gen.d50_m(), 31e-6, 3e-6);
  EXPECT_GT(gen.solid_volume_m3(), 0.0);
  GenerationSpec g = small();
  g.box_m[1] = 0;
  EXPECT_NE(error_of(g).find("gen.toml: key 'specimen.box'"), std::string::npos);
  g = small();
  g.solid_volume_m3 = 1.0;
  EXPECT_NE(error_of(g).find("key 'specimen.solid_volume'"), std::string::npos);
  g = small();
  g.n = 20000;
  EXPECT_NE(error_of(g).find("exceeds the box volume"), std::string::npos);
  g = small();
  g.shell_m = 20e-6;
  EXPECT_NE(error_of(g).find("key 'specimen.shell'"), std::string::npos);
  g = small();
  g.packing_fractions = {1.5};
  EXPECT_NE(error_of(g).find("key 'packing.fractions' holds 1.5"), std::string::npos);
}

}  // namespace
}  // namespace flexdem::specimen
