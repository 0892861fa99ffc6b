// `flexdem bend` to fracture (issue 12, part 3): with bonds breaking, the run ends when the force
// has dropped below test.stop_drop of its peak, and result.json reports the peak, the flexural
// strength, the strain at the peak, the first break and the work of fracture, consistent with
// the recorded curve; the plot script draws the crack path.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "support/cli.hpp"
#include "support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using flexdem::testing::run_flexdem;
using flexdem::testing::slurp;

// The lattice beam of test_bend_resume.cpp, with bonds that break from about a third of the
// way on and a fit window early enough to lie before the first break.
constexpr const char* kConfig = R"(
[specimen]
source = "lattice"
[lattice]
n = [41, 4, 4]
jitter = 0.01
[strength]
distribution = "normal"
sigma_c = "2 MPa"
tau_c = "2 MPa"
cv = 0.2
[test]
span = "1.1 mm"
dz_max = "3 um"
v_load = "20 mm/s"
fit_window = [0.005, 0.03]
[damping]
viscous_rate = 1e5
[output]
plots = false
[run]
record_every = 10
)";

double number(const std::string& json, const std::string& key) {
  const auto k = json.find("\"" + key + "\": ");
  if (k == std::string::npos) {
    ADD_FAILURE() << "no key " << key << " in " << json;
    return NAN;
  }
  return std::strtod(json.c_str() + k + key.size() + 4, nullptr);
}

struct Curve {
  std::vector<double> dz, f;
};
Curve read_curve(const fs::path& csv) {
  std::istringstream in(slurp(csv));
  std::string line;
  std::getline(in, line);
  // Columns: time_s, dz_m, four support forces, F_upper_N, ...
  std::vector<std::string> names;
  for (std::stringstream h(line); std::getline(h, line, ',');) names.push_back(line);
  const auto col = [&](const std::string& n) {
    return static_cast<std::size_t>(std::find(names.begin(), names.end(), n) - names.begin());
  };
  const std::size_t cdz = col("dz_m"), cf = col("F_upper_N");
  Curve c;
  std::string row;
  while (std::getline(in, row)) {
    std::vector<double> v;
    for (std::stringstream r(row); std::getline(r, line, ',');) v.push_back(std::stod(line));
    c.dz.push_back(v.at(cdz)), c.f.push_back(v.at(cf));
  }
  return c;
}

TEST(BendFracture, the_run_stops_after_the_force_drop_and_reports_strength_consistent_with_its_curve) {
  const fs::path d = flexdem::test::temp_dir("flexdem-bend-fracture");
  fs::remove_all(d);
  fs::create_directories(d);
  std::ofstream(d / "bend.toml") << kConfig;
  const auto r = run_flexdem("bend " + (d / "bend.toml").string() + " -o " + (d / "out").string() +
                             " --threads 1");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string res = slurp(d / "out" / "result.json");
  EXPECT_NE(res.find("\"stopped_by\": \"force_drop\""), std::string::npos) << res;
  const Curve c = read_curve(d / "out" / "force_displacement.csv");
  ASSERT_GT(c.f.size(), 20u);
  const double f_max = number(res, "F_max_N"), dz_peak = number(res, "dz_at_F_max_m");
  // The peak is tracked every step; the curve is recorded every 10 steps.
  const double f_rec = *std::max_element(c.f.begin(), c.f.end());
  EXPECT_GE(f_max, f_rec);
  EXPECT_LT(f_max, 1.05 * f_rec);
  // It stopped well before dz_max, with the last force below 0.3 of the peak.
  EXPECT_LT(c.f.back(), 0.3 * f_max);
  EXPECT_LT(c.dz.back(), 3e-6);
  // sigma_f = 3 F_max L / (2 w h^2), strain 6 h dz / L^2 (3-point), with the nominal box of the
  // lattice (41 x 4 x 4 cells of 32 um).
  const double L = 1.1e-3, w = 4 * 32e-6, h = 4 * 32e-6;
  EXPECT_NEAR(number(res, "flexural_strength_Pa"), 3 * f_max * L / (2 * w * h * h),
              1e-8 * 3 * f_max * L / (2 * w * h * h));
  EXPECT_NEAR(number(res, "strain_at_peak"), 6 * h * dz_peak / (L * L), 1e-8 * 6 * h * dz_peak / (L * L));
  // The first break lies on the curve (the peak itself may come just before it: the beam rings
  // a little), and the count matches breaks.csv.
  const double first = number(res, "first_break_m");
  EXPECT_GT(first, 0);
  EXPECT_LT(first, c.dz.back());
  const std::string breaks = slurp(d / "out" / "breaks.csv");
  const auto n_lines = std::count(breaks.begin(), breaks.end(), '\n');
  EXPECT_EQ(number(res, "n_broken_bonds"), static_cast<double>(n_lines - 1));
  // The work of fracture is the area under the curve over w h: the per-step trapezoid against
  // the recorded one, which differs by the coarser sampling only.
  double area = 0;
  for (std::size_t k = 1; k < c.f.size(); ++k)
    area += 0.5 * (c.f[k] + c.f[k - 1]) * (c.dz[k] - c.dz[k - 1]);
  EXPECT_NEAR(number(res, "work_of_fracture_J_per_m2"), area / (w * h), 0.05 * area / (w * h));
  // E comes from the window before the first break.
  EXPECT_GT(number(res, "E_Pa"), 0);
  // A final snapshot of the broken beam, and the crack-path plot.
  EXPECT_NE(slurp(d / "out" / "force_network.csv").find('\n'), std::string::npos);
  const auto plot = run_flexdem("bend " + (d / "bend.toml").string() + " -o " +
                                (d / "plotted").string() + " --threads 1 --set output.plots=true");
  ASSERT_EQ(plot.status, 0) << plot.output;
  EXPECT_TRUE(fs::exists(d / "plotted" / "crack_path.png")) << plot.output;
  EXPECT_TRUE(fs::exists(d / "plotted" / "force_displacement.png")) << plot.output;
}

}  // namespace
