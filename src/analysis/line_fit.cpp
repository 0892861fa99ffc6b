#include "analysis/line_fit.hpp"

#include <cmath>

namespace flexdem {

LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y) {
  LineFit f;
  f.n = x.size();
  // Two points fit any line exactly and leave no degree of freedom for the standard error.
  if (f.n < 3) return f;
  const double n = static_cast<double>(f.n);
  double mx = 0, my = 0;
  for (std::size_t k = 0; k < f.n; ++k) mx += x[k], my += y[k];
  mx /= n, my /= n;
  double sxx = 0, sxy = 0, syy = 0;
  for (std::size_t k = 0; k < f.n; ++k) {
    sxx += (x[k] - mx) * (x[k] - mx);
    sxy += (x[k] - mx) * (y[k] - my);
    syy += (y[k] - my) * (y[k] - my);
  }
  f.slope = sxy / sxx;
  f.intercept = my - f.slope * mx;
  double sse = 0;
  for (std::size_t k = 0; k < f.n; ++k) {
    const double r = y[k] - (f.slope * x[k] + f.intercept);
    sse += r * r;
  }
  f.r2 = syy > 0 ? 1.0 - sse / syy : 1.0;
  f.slope_std_err = std::sqrt(sse / (n - 2) / sxx);
  return f;
}

}  // namespace flexdem
