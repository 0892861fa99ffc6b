#pragma once
// Least-squares straight line y = slope x + intercept through recorded points: the modulus of a
// virtual test is the slope of its loading curve over the fit window (force over deflection in
// bending, spec §5; stress over strain in compression, docs/compression.md).
#include <cstddef>
#include <vector>

namespace flexdem {

struct LineFit {
  double slope = 0, intercept = 0, r2 = 0, slope_std_err = 0;
  std::size_t n = 0;  // points fitted; fewer than 3 leave the other members 0
};

/// With means mx, my and Sxx = sum (x - mx)^2, Sxy = sum (x - mx)(y - my), Syy likewise:
/// slope = Sxy / Sxx, intercept = my - slope mx, r2 = 1 - SSE / Syy (1 when Syy = 0) and the
/// standard error of the slope sqrt(SSE / (n - 2) / Sxx), SSE the sum of squared residuals.
LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace flexdem
