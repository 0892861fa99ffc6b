// The compression run's observer (tests_virtual/compress_run.hpp): the fit takes stress over
// gauge strain where the nominal strain lies in the window, the quasi-static indicator over those
// points only, and the last stress whatever the window.
#include <gtest/gtest.h>

#include <vector>

#include "tests_virtual/compress_run.hpp"

namespace flexdem::compression {
namespace {

Record rec(double nominal, double gauge, double stress, double ke, double el) {
  return {0, 0, nominal, gauge, stress, 0, 0, ke, el};
}

TEST(CompressRun, the_fit_takes_the_window_of_nominal_strain_and_keeps_the_last_stress) {
  FitObserver f;
  f.window = {0.3, 1.0};
  const double strain_max = 1e-3;
  f.add(rec(0.2e-3, 0.19e-3, 1e6, 0.5, 1), strain_max);    // before the window
  f.add(rec(0.5e-3, 0.48e-3, 5e6, 0.002, 1), strain_max);  // in it
  f.add(rec(1.0e-3, 0.97e-3, 9e6, 0.004, 1), strain_max);  // its end
  EXPECT_EQ(f.eps, (std::vector<double>{0.48e-3, 0.97e-3}));
  EXPECT_EQ(f.sigma, (std::vector<double>{5e6, 9e6}));
  EXPECT_DOUBLE_EQ(f.ke_max, 0.004);
  EXPECT_EQ(f.stress_end_Pa, 9e6);
}

}  // namespace
}  // namespace flexdem::compression
