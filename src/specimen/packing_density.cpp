#include "specimen/packing_density.hpp"

#include <charconv>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace flexdem::specimen {
namespace {

std::string num(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

}  // namespace

PackingDensity nested_cuboid_density(const Particles& p, const Vec3& centre,
                                     const std::vector<std::array<double, 3>>& sizes) {
  if (sizes.empty()) throw std::invalid_argument("nested_cuboid_density: no cuboid sizes given");
  for (std::size_t k = 0; k < sizes.size(); ++k)
    for (int a = 0; a < 3; ++a)
      if (!std::isfinite(sizes[k][a]) || !(sizes[k][a] > 0))
        throw std::invalid_argument("nested_cuboid_density: cuboid " + std::to_string(k) +
                                    " side " + "xyz"[a] + " must be positive and finite, got " +
                                    num(sizes[k][a]));
  PackingDensity out;
  out.cuboids_m = sizes;
  const double c[3] = {centre.x, centre.y, centre.z};
  for (const auto& L : sizes) {
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) lo[a] = c[a] - 0.5 * L[a], hi[a] = c[a] + 0.5 * L[a];
    double vol = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.x[i] < lo[0] || p.x[i] >= hi[0] || p.y[i] < lo[1] || p.y[i] >= hi[1] ||
          p.z[i] < lo[2] || p.z[i] >= hi[2])
        continue;
      const double r = p.radius[i];
      vol += r * r * r;
    }
    vol *= 4.0 / 3.0 * std::numbers::pi;
    out.density.push_back(vol / (L[0] * L[1] * L[2]));
  }
  double sum = 0;
  for (double d : out.density) sum += d;
  out.mean = sum / static_cast<double>(out.density.size());
  return out;
}

std::vector<std::array<double, 3>> default_cuboids(const std::array<double, 3>& box_m,
                                                   double d50_m) {
  if (!std::isfinite(d50_m) || !(d50_m > 0))
    throw std::invalid_argument("default_cuboids: d50 must be positive, got " +
                                num(d50_m));
  const double margin = 2 * d50_m;
  std::array<double, 3> inner{};
  for (int a = 0; a < 3; ++a) {
    inner[a] = box_m[a] - 2 * margin;
    if (!std::isfinite(box_m[a]) || !(inner[a] > 0))
      throw std::invalid_argument(std::string("default_cuboids: box side ") + "xyz"[a] + " = " +
                                  num(box_m[a]) +
                                  " m leaves nothing inside the 2 * d50 margins (d50 = " +
                                  num(d50_m) + " m)");
  }
  std::vector<std::array<double, 3>> out;
  for (const double f : {0.6, 0.7, 0.8, 0.9, 1.0})
    out.push_back({f * inner[0], f * inner[1], f * inner[2]});
  return out;
}

}  // namespace flexdem::specimen
