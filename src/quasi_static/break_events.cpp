#include "quasi_static/break_events.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "core/bond_laws.hpp"
#include "quasi_static/petsc_env.hpp"

namespace flexdem::quasi_static {

double max_ratio(const Ratios& r) {
  double v = -std::numeric_limits<double>::infinity();
  for (const laws::FailureRatio& x : r) v = std::max(v, x.ratio);
  return mpi_max(v);
}

double crossing_level(double a, const Ratios& ra, double b, const Ratios& rb) {
  // The crossing nearest to a along the way a -> b: the smallest t = (level - a)/(b - a).
  double t_min = 1.0;
  const std::size_t n = std::min(ra.size(), rb.size());
  for (std::size_t k = 0; k < n; ++k) {
    const double x = ra[k].ratio, y = rb[k].ratio;
    if (!(y >= 1.0) || !(x < 1.0) || !std::isfinite(x)) continue;
    const double t = (1.0 - x) / (y - x);
    t_min = std::min(t_min, t);
  }
  t_min = -mpi_max(-t_min);
  return a + t_min * (b - a);
}

namespace {

// One selected bond as doubles, for the gather: the fields of StaticBreak that its owner knows.
constexpr std::size_t kFields = 11;

template <class L>
void pack(const State& s, const BondTable<L>& b, std::size_t table, std::size_t k,
          const laws::FailureRatio& fr, std::vector<double>& out) {
  const Vec3 at = bond_point(s.particles, b.i[k], b.j[k]);
  const laws::FailureMeasures fm = L::failure_measures_at(b.col, k);
  out.insert(out.end(), {static_cast<double>(table), static_cast<double>(b.id_i[k]),
                         static_cast<double>(b.id_j[k]), fr.ratio,
                         static_cast<double>(static_cast<int>(fr.mode)), at.x, at.y, at.z,
                         fm.normal, fm.shear, L::spring_energy_at(b.col, k)});
}

}  // namespace

std::vector<StaticBreak> break_bonds_at(State& s, const System& sys, const Ratios& r,
                                        double threshold, const BreakPlace& at) {
  // This rank's bonds at or past the threshold.
  std::vector<double> mine;
  std::size_t t = 0;
  s.bonds.for_each([&](const auto& b) {
    const std::size_t off = sys.bonds_before(t);
    for (std::size_t k = 0; k < b.size(); ++k)
      if (b.intact[k] && r[off + k].ratio >= threshold) pack(s, b, t, k, r[off + k], mine);
    ++t;
  });
  const std::vector<double> all = mpi_allgather(mine);
  // The event's bonds are at ratios equal within the tolerance and break together: in table and
  // particle-id order, which rounding does not change (the order of ratios that agree to 1e-9
  // differs between linear methods and process counts).
  std::vector<std::size_t> order(all.size() / kFields);
  for (std::size_t c = 0; c < order.size(); ++c) order[c] = c;
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    const double* a = &all[kFields * x];
    const double* b = &all[kFields * y];
    if (a[0] != b[0]) return a[0] < b[0];
    if (a[1] != b[1]) return a[1] < b[1];
    return a[2] < b[2];
  });
  std::vector<StaticBreak> out;
  out.reserve(order.size());
  for (std::size_t c : order) {
    const double* v = &all[kFields * c];
    StaticBreak br;
    br.at = at;
    br.ratio = v[3];
    BondBreak& bb = br.bond;
    bb.step = at.increment, bb.time_s = at.time_s;
    bb.id_i = static_cast<std::int64_t>(v[1]), bb.id_j = static_cast<std::int64_t>(v[2]);
    bb.x = v[5], bb.y = v[6], bb.z = v[7];
    bb.mode = static_cast<laws::BondFailure>(static_cast<int>(v[4]));
    bb.sigma_max_Pa = v[8], bb.tau_max_Pa = v[9], bb.energy_J = v[10];
    // The copies this rank holds (a slab holds a bond wherever it holds an end).
    std::size_t table = 0;
    s.bonds.for_each([&](auto& b) {
      using L = typename std::decay_t<decltype(b)>::Law;
      if (table++ != static_cast<std::size_t>(v[0])) return;
      bb.law = L::name;
      for (std::size_t k = 0; k < b.size(); ++k)
        if (b.id_i[k] == bb.id_i && b.id_j[k] == bb.id_j) {
          b.intact[k] = 0;
          bb.bond = k;
          break;
        }
    });
    s.energy.fracture += bb.energy_J;
    out.push_back(br);
  }
  return out;
}

}  // namespace flexdem::quasi_static
