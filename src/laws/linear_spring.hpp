#pragma once
// A plain linear spring bond: a central force along the line of centres,
//   T = k (|x_j - x_i| - L0)   (tension positive),   F_j = -T n,
// no shear, twist or bending stiffness, no moments. Its one strength is a tensile force F_c: the
// spring breaks when T >= F_c. The simplest bonded-network model (a spring network; e.g. the
// bond of the Born/central-force lattices); it is here as the second law of the generic bond
// stage (step/bond_stage.hpp) and as a check that a law is one header (laws/bond_pair.hpp).
//
// Pure: geometry, parameters and history in, loads out. No I/O, no allocation, no virtual call.
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string_view>
#include <type_traits>

#include "laws/bond_pair.hpp"
#include "laws/field.hpp"
#include "laws/pair_stiffness.hpp"

namespace flexdem::laws {

struct LinearSpring {
  enum Column : std::size_t { col_k, col_rest_length, col_f_c, col_tension, n_columns };
  static constexpr std::array<Field, n_columns> fields{{
      {"k", "N/m", FieldKind::parameter},
      {"rest_length", "m", FieldKind::parameter},
      {.name = "f_c", .unit = "N", .kind = FieldKind::parameter,
       .absent_value = std::numeric_limits<double>::infinity(), .infinite_ok = true},
      {"tension", "N", FieldKind::history, "tension"},
  }};
  static constexpr std::string_view name = "linear_spring";

  struct Params {
    double k;            // stiffness [N/m]
    double rest_length;  // L0 [m]
  };
  /// The tension of the last evaluation, kept for output (the force follows from positions).
  struct History {
    double T;  // [N]
  };
  using Geometry = BondGeometry;
  using Load = BondLoad;

  [[gnu::always_inline]] static inline void eval(const Geometry& g, const Params& p, History& h,
                                                 Load& out) {
    const double dist = std::sqrt(g.dx * g.dx + g.dy * g.dy + g.dz * g.dz);
    const double inv = 1.0 / dist;
    const double T = p.k * (dist - p.rest_length);
    const double f = -T * inv;  // F_j = -T n = -T d/|d|
    out.fx = f * g.dx, out.fy = f * g.dy, out.fz = f * g.dz;
    out.mix = out.miy = out.miz = 0.0;
    out.mjx = out.mjy = out.mjz = 0.0;
    h.T = T;
  }
  /// Elastic energy T^2 / (2 k) [J].
  static inline double energy(const Params& p, const History& h) { return 0.5 * h.T * h.T / p.k; }
  /// Tangent stiffness [12][12] at unit normal n: the normal spring alone (the material tangent;
  /// the geometric term T/|d| of a spring under load is left out, as for the parallel bond).
  static inline void tangent_stiffness(const double (&n)[3], double li, double lj, const Params& p,
                                       double (&K)[12][12]) {
    pair_tangent(n, li, lj, PairSprings{p.k, 0.0, 0.0, 0.0}, K);
  }

  // ---- the generic bond stage's interface (laws/bond_pair.hpp) ----
  template <class Row>
  static void swap_ends(Row&) {}  // symmetric: nothing to turn
  struct Cached {};
  template <class Table>
  static Cached cache(const Table&) {
    return {};
  }
  struct Context {};
  template <class M>
  static Context context(const M&, const Cached&) {
    return {};
  }
  template <class F>
  static void with_variant(const Context&, F&& f) {
    f(std::false_type{});
  }
  template <bool Fail, class Variant, class Cols>
  [[gnu::always_inline]] static inline void eval_row(Cols& c, std::size_t k, const Geometry& g,
                                                     const Context&, Variant, double /*dt*/,
                                                     Load& out, double& margin_normal,
                                                     double& margin_shear) {
    const Params prm{c[col_k][k], c[col_rest_length][k]};
    History h{c[col_tension][k]};
    eval(g, prm, h, out);
    c[col_tension][k] = h.T;
    if constexpr (Fail) {
      margin_normal = h.T - c[col_f_c][k];  // >= 0: broken in tension
      margin_shear = -std::numeric_limits<double>::infinity();
    }
  }
  static constexpr bool can_fail = true;
  using Failure = BondFailure;
  static inline Failure failure_mode(double normal, double) {
    return normal >= 0 ? Failure::tension : Failure::none;
  }
  template <class Table>
  static bool failure_possible(const Table& b) {
    for (std::size_t k = 0; k < b.size(); ++k)
      if (b.intact[k] && std::isfinite(b.col[col_f_c][k])) return true;
    return false;
  }

  // ---- per row, for the consumers of bonds (laws/bond_pair.hpp) ----
  template <class Cols>
  static PairSprings springs_at(const Cols& c, std::size_t k) {
    return {c[col_k][k], 0.0, 0.0, 0.0};
  }
  template <class Cols>
  static PairSprings tangent_springs_at(const Cols& c, std::size_t k, double, const Context&) {
    return springs_at(c, k);
  }
  template <class Cols>
  static double spring_energy_at(const Cols& c, std::size_t k) {
    return energy({c[col_k][k], c[col_rest_length][k]}, {c[col_tension][k]});
  }
  template <class Cols>
  static double contact_energy_at(const Cols&, std::size_t, double, const Context&) {
    return 0.0;  // no contact part: a spring network
  }
  template <class Cols>
  static double compressive_force_at(const Cols& c, std::size_t k, double, const Context&) {
    return -c[col_tension][k];
  }
  /// Its strength is a force: the tension [N] is the measure.
  template <class Cols>
  static FailureMeasures failure_measures_at(const Cols& c, std::size_t k) {
    return {c[col_tension][k], 0.0};
  }
  /// The tension over its strength T/F_c (0 for an infinite F_c).
  template <class Cols>
  static FailureRatio failure_ratio_at(const Cols& c, std::size_t k) {
    return {c[col_tension][k] / c[col_f_c][k], Failure::tension};
  }
};

}  // namespace flexdem::laws
