#include "quasi_static/tangent_inverse.hpp"

#include "quasi_static/factored_tangent.hpp"
#include "quasi_static/iterative_tangent.hpp"

namespace flexdem::quasi_static {

const std::vector<std::string>& linear_methods() {
  static const std::vector<std::string> m = {"auto", "cholesky", "cg-gamg", "cg-hypre"};
  return m;
}

std::string resolve_method(const std::string& method, std::size_t particles,
                           std::size_t direct_max_particles) {
  if (method != "auto") return method;
  return particles <= direct_max_particles ? "cholesky" : "cg-gamg";
}

std::unique_ptr<TangentInverse> make_tangent_inverse(const std::string& method, const Layout& layout,
                                                     const std::vector<double>& x,
                                                     const std::vector<double>& y,
                                                     const std::vector<double>& z, double rtol,
                                                     double length_m) {
  if (method == "cholesky") return std::make_unique<FactoredTangent>(layout, rtol, length_m);
  return std::make_unique<IterativeTangent>(layout, method, x, y, z, rtol, length_m);
}

}  // namespace flexdem::quasi_static
