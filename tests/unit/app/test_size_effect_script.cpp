// examples/size-effect/collect.py: from bend results of two beam sizes whose strengths follow
// Weibull's weakest link exactly, it reports the effective volumes V_eff = L w h / (2 (m + 1)^2),
// the prediction through the smaller size, and a fitted exponent of -1/m; without a Weibull
// modulus it stops with a message.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>

#include "support/cli.hpp"
#include "support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;

void result(const fs::path& dir, double L, double w, double h, double sigma) {
  fs::create_directories(dir);
  std::ofstream(dir / "result.json") << fmt::format(
      "{{\n  \"span_m\": {:.17g},\n  \"w_m\": {:.17g},\n  \"h_m\": {:.17g},\n  "
      "\"flexural_strength_Pa\": {:.17g},\n  \"n_broken_bonds\": 10\n}}\n",
      L, w, h, sigma);
}

int collect(const fs::path& d, const std::string& args) {
  const std::string cmd = "/usr/bin/python3 " FLEXDEM_SOURCE_DIR "/examples/size-effect/collect.py " +
                          args + " >'" + (d / "out.txt").string() + "' 2>&1";
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

TEST(SizeEffectScript, weakest_link_strengths_give_the_exponent_minus_one_over_m) {
  const fs::path d = flexdem::test::temp_dir("flexdem-size-effect-script");
  fs::remove_all(d);
  fs::create_directories(d / "weibull");
  const double m = 10;
  std::ofstream(d / "weibull" / "weibull.json") << "{\"n\": 30, \"m\": 10}\n";
  // The second beam twice as large in every length: V and V_eff 8 times larger.
  const double s1 = 25e6, s2 = s1 * std::pow(8.0, -1.0 / m);
  result(d / "small", 3.6e-3, 235e-6, 256e-6, s1);
  result(d / "large", 7.2e-3, 470e-6, 512e-6, s2);
  ASSERT_EQ(collect(d, (d / "out").string() + " " + (d / "weibull").string() + " " +
                           (d / "large").string() + " " + (d / "small").string()),
            0)
      << flexdem::testing::slurp(d / "out.txt");
  const std::string md = flexdem::testing::slurp(d / "out" / "size_effect.md");
  EXPECT_NE(md.find("V_eff^-0.1 over the sizes"), std::string::npos) << md;
  // V_eff of the small beam: 3.6 x 0.235 x 0.256 mm^3 / (2 x 11^2).
  const double veff = 3.6 * 0.235 * 0.256 / (2 * 121.0);
  EXPECT_NE(md.find(fmt::format("| {:.4g} |", veff)), std::string::npos) << md;
  // The prediction for the large beam is its own strength.
  EXPECT_NE(md.find(fmt::format("| {:.4g} | {:.3g} | {:.4g} |", s2 * 1e-6, NAN, s2 * 1e-6)),
            std::string::npos)
      << md;
  EXPECT_TRUE(fs::exists(d / "out" / "size_effect.png"));
  fs::remove_all(d);
}

TEST(SizeEffectScript, without_a_weibull_fit_it_stops_with_a_message) {
  const fs::path d = flexdem::test::temp_dir("flexdem-size-effect-script-bad");
  fs::remove_all(d);
  fs::create_directories(d / "weibull");
  result(d / "small", 3.6e-3, 235e-6, 256e-6, 25e6);
  EXPECT_NE(collect(d, (d / "out").string() + " " + (d / "weibull").string() + " " +
                           (d / "small").string()),
            0);
  EXPECT_NE(flexdem::testing::slurp(d / "out.txt").find("weibull.json"), std::string::npos)
      << flexdem::testing::slurp(d / "out.txt");
  fs::remove_all(d);
}

}  // namespace
