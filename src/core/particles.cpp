#include "core/particles.hpp"

#include <algorithm>
#include <numeric>

namespace flexdem {

void Particles::reserve(std::size_t n) {
  for (auto* a : double_arrays()) a->reserve(n);
  id.reserve(n);
  material.reserve(n);
  motion.reserve(n);
}

std::size_t Particles::add(std::int64_t pid, const Vec3& p, double r, double r_contact,
                           double density, std::uint16_t mat) {
  const double m = density * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  const double I = 0.4 * m * r * r;
  x.push_back(p.x), y.push_back(p.y), z.push_back(p.z);
  for (auto* a : {&vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz}) a->push_back(0.0);
  radius.push_back(r);
  contact_radius.push_back(r_contact);
  inv_mass.push_back(1.0 / m);
  inv_inertia.push_back(1.0 / I);
  qw.push_back(1.0), qx.push_back(0.0), qy.push_back(0.0), qz.push_back(0.0);
  id.push_back(pid);
  material.push_back(mat);
  motion.push_back(Motion::free);
  return id.size() - 1;
}

std::vector<std::uint32_t> Particles::index_by_id_sorted() const {
  std::vector<std::uint32_t> order(size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return id[a] < id[b]; });
  return order;
}

}  // namespace flexdem
