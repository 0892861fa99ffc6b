#include "analysis/structure.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "neighbor/cell_grid.hpp"
#include "specimen/psd.hpp"

namespace flexdem {

namespace {

constexpr double kPi = std::numbers::pi;

/// Distance of a centre from the nearest face of the box [L, w, h] centred at the origin
/// (negative outside).
double face_distance(const Particles& p, std::size_t a, const std::array<double, 3>& box) {
  return std::min({0.5 * box[0] - std::fabs(p.x[a]), 0.5 * box[1] - std::fabs(p.y[a]),
                   0.5 * box[2] - std::fabs(p.z[a])});
}

const avec<double>& coordinate(const Particles& p, int axis) {
  return axis == 0 ? p.x : axis == 1 ? p.y : p.z;
}

/// Number of equal bins of width close to `width` that tile `span` (at least one).
std::size_t bins_for(double span, double width) {
  return static_cast<std::size_t>(std::max(1.0, std::round(span / width)));
}

/// Quantile with specimen::number_quantile's convention (item k of n at (k + 1/2) / n, linear
/// between, clamped), for values that may be negative, which that function rejects.
double sorted_quantile(const std::vector<double>& v, double q) {
  const double pos = q * static_cast<double>(v.size()) - 0.5;
  if (pos <= 0) return v.front();
  const auto k = static_cast<std::size_t>(pos);
  if (k + 1 >= v.size()) return v.back();
  const double f = pos - static_cast<double>(k);
  return v[k] + f * (v[k + 1] - v[k]);
}

Rdf radial_distribution(const Particles& p, const std::array<double, 3>& box, double d50,
                        double inner_margin, const StructureParams& prm) {
  Rdf out;
  out.r_max_m = prm.rdf_max_d50 * d50;
  const std::size_t nb = bins_for(out.r_max_m, prm.rdf_bin_d50 * d50);
  out.bin_m = out.r_max_m / static_cast<double>(nb);
  // Guard zone (minus sampling): centres lie at least r_max + clearance from every face, so the
  // sphere of radius r_max around each stays `clearance` inside the box. Particle centres lie at
  // least their radius from the walls; with the default clearance d50,3 / 2 no shell reaches
  // into the layer where the centres of median particles cannot be, and g needs no correction
  // for the walls. These centres are the inner region's particles when the inner margin is the
  // larger; with the defaults (3.5 d50,3 > 1.5 d50,3) a smaller core.
  out.centre_margin_m = std::max(inner_margin, out.r_max_m + prm.rdf_clearance_d50 * d50);
  out.pairs.assign(nb, 0);
  out.g.assign(nb, 0.0);
  out.r_m.resize(nb);
  for (std::size_t k = 0; k < nb; ++k) out.r_m[k] = (static_cast<double>(k) + 0.5) * out.bin_m;
  // Cells of edge r_max: every neighbour within r_max lies in one of the 27 cells around.
  const CellGrid grid = make_cell_grid(p, out.r_max_m);
  const double r2max = out.r_max_m * out.r_max_m, inv_bin = 1.0 / out.bin_m;
  std::int64_t total = 0;
  for (std::size_t a = 0; a < p.size(); ++a) {
    if (face_distance(p, a, box) < out.centre_margin_m) continue;
    ++out.n_centres;
    grid.for_each_near(p.x[a], p.y[a], p.z[a], [&](std::uint32_t c) {
      if (c == a) return;
      const double dx = p.x[c] - p.x[a], dy = p.y[c] - p.y[a], dz = p.z[c] - p.z[a];
      const double r2 = dx * dx + dy * dy + dz * dz;
      if (r2 >= r2max) return;
      ++out.pairs[std::min(static_cast<std::size_t>(std::sqrt(r2) * inv_bin), nb - 1)];
      ++total;
    });
  }
  if (out.n_centres == 0 || total == 0) return out;
  // n is the number density around the centres: their mean number of neighbours within r_max
  // over 4/3 pi r_max^3, so g averages to 1 over that sphere (a truncation error of order
  // 1 / (n 4/3 pi r_max^3), about 1 % at 3 d50,3). The count of centres in a sub-box (e.g. the
  // inner region's N / V) is biased by the wall layering: the box's faces fall between layers
  // of centres. On the reference specimen it gives 15 % less than the neighbour count, whereas
  // the volume-based solid fraction of the inner region (0.603, by sampling points) over the mean
  // particle volume agrees with the neighbour count within 2 %.
  const double v_max = 4.0 / 3.0 * kPi * out.r_max_m * out.r_max_m * out.r_max_m;
  out.number_density_m3 =
      static_cast<double>(total) / (static_cast<double>(out.n_centres) * v_max);
  // g(r) = dN / (N_c n dV): the neighbours per centre in the shell [r, r + dr] over the number
  // an ideal gas of density n would put there, with the exact shell volume
  // dV = 4/3 pi (r_hi^3 - r_lo^3) in place of 4 pi r^2 dr (which is poor in the first bins).
  // So n g dV summed over a peak is the mean number of neighbours in that shell, whatever n.
  for (std::size_t k = 0; k < nb; ++k) {
    const double lo = static_cast<double>(k) * out.bin_m, hi = lo + out.bin_m;
    const double dv = 4.0 / 3.0 * kPi * (hi * hi * hi - lo * lo * lo);
    out.g[k] = static_cast<double>(out.pairs[k]) /
               (static_cast<double>(out.n_centres) * out.number_density_m3 * dv);
  }
  return out;
}

GapHistogram gap_histogram(const Particles& p, const Bonds& b, const StructureParams& prm) {
  GapHistogram h;
  const std::size_t nb = bins_for(prm.gap_max_m - prm.gap_min_m, prm.gap_bin_m);
  const double w = (prm.gap_max_m - prm.gap_min_m) / static_cast<double>(nb);
  h.edges_m.resize(nb + 1);
  for (std::size_t k = 0; k <= nb; ++k) h.edges_m[k] = prm.gap_min_m + static_cast<double>(k) * w;
  h.edges_m[nb] = prm.gap_max_m;
  h.counts.assign(nb, 0);
  std::vector<double> gaps;
  gaps.reserve(b.size());
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (!b.intact[k]) continue;
    const auto i = b.i[k], j = b.j[k];
    const double g = norm(p.pos(j) - p.pos(i)) - p.radius[i] - p.radius[j];  // spec §3
    gaps.push_back(g);
    if (g < 0) ++h.overlapping;
    if (g < prm.gap_min_m) ++h.underflow;
    else if (g > prm.gap_max_m) ++h.overflow;
    else ++h.counts[std::min(static_cast<std::size_t>((g - prm.gap_min_m) / w), nb - 1)];
  }
  if (gaps.empty()) return h;
  double sum = 0;
  for (double g : gaps) sum += g;
  h.mean_m = sum / static_cast<double>(gaps.size());
  std::sort(gaps.begin(), gaps.end());
  h.min_m = gaps.front(), h.max_m = gaps.back();
  h.q10_m = sorted_quantile(gaps, 0.1), h.q50_m = sorted_quantile(gaps, 0.5);
  h.q90_m = sorted_quantile(gaps, 0.9);
  return h;
}

std::string json_array(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t k = 0; k < v.size(); ++k) s += fmt::format("{}{:.10g}", k ? ", " : "", v[k]);
  return s + "]";
}

std::string json_array(const std::vector<std::int64_t>& v) {
  std::string s = "[";
  for (std::size_t k = 0; k < v.size(); ++k) s += fmt::format("{}{}", k ? ", " : "", v[k]);
  return s + "]";
}

std::string json_array3(const std::array<double, 3>& v) {
  return json_array(std::vector<double>(v.begin(), v.end()));
}

std::string json_profile(const DensityProfile& d) {
  return fmt::format("{{\"slab_m\": {:.10g}, \"centre_m\": {}, \"solid_fraction\": {}}}", d.slab_m,
                     json_array(d.centre_m), json_array(d.solid_fraction));
}

std::pair<double, double> min_max(const std::vector<double>& v) {
  if (v.empty()) return {0.0, 0.0};
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  return {*lo, *hi};
}

}  // namespace

DensityProfile density_profile(const Particles& p, const std::array<double, 3>& box, int axis,
                               double slab_m) {
  DensityProfile d;
  d.axis = axis;
  const double side = box[static_cast<std::size_t>(axis)];
  const std::size_t n = bins_for(side, slab_m);
  d.slab_m = side / static_cast<double>(n);
  const double lo = -0.5 * side;
  const double area = box[0] * box[1] * box[2] / side;  // the slab's face
  std::vector<double> vol(n, 0.0);
  const avec<double>& c = coordinate(p, axis);
  for (std::size_t a = 0; a < p.size(); ++a) {
    const double r = p.radius[a];
    // V(u1, u2) = pi (r^2 u - u^3 / 3) |_{u1}^{u2}: the sphere's volume between the planes at
    // u1 and u2 from its centre (-r <= u1 <= u2 <= r), a spherical segment. Slabs outside
    // [0, n) are not counted: a sphere poking out of the box adds only its part inside.
    auto primitive = [r](double u) { return kPi * (r * r * u - u * u * u / 3.0); };
    const double k0 = std::floor((c[a] - r - lo) / d.slab_m);
    const double k1 = std::floor((c[a] + r - lo) / d.slab_m);
    const auto first = static_cast<std::size_t>(std::clamp(k0, 0.0, static_cast<double>(n - 1)));
    const auto last = static_cast<std::size_t>(std::clamp(k1, 0.0, static_cast<double>(n - 1)));
    for (std::size_t k = first; k <= last; ++k) {
      const double u1 = std::max(lo + static_cast<double>(k) * d.slab_m - c[a], -r);
      const double u2 = std::min(lo + static_cast<double>(k + 1) * d.slab_m - c[a], r);
      if (u2 > u1) vol[k] += primitive(u2) - primitive(u1);
    }
  }
  d.centre_m.resize(n);
  d.solid_fraction.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    d.centre_m[k] = lo + (static_cast<double>(k) + 0.5) * d.slab_m;
    d.solid_fraction[k] = vol[k] / (area * d.slab_m);
  }
  return d;
}

SymEigen3 symmetric_eigen(const std::array<std::array<double, 3>, 3>& m) {
  // Cyclic Jacobi (Golub & Van Loan §8.5): each rotation zeroes one off-diagonal entry; for a
  // 3 x 3 matrix a handful of sweeps reach rounding, and the vectors stay orthonormal. A
  // closed-form (trigonometric) solution loses accuracy near repeated eigenvalues, which an
  // isotropic fabric (all 1/3) has.
  double a[3][3], v[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  double scale = 0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) a[r][c] = 0.5 * (m[r][c] + m[c][r]), scale += a[r][c] * a[r][c];
  constexpr int pq[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  for (int sweep = 0; sweep < 50; ++sweep) {
    const double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    if (off <= 1e-36 * scale) break;
    for (const auto& e : pq) {
      const int P = e[0], Q = e[1];
      if (a[P][Q] == 0) continue;
      // The rotation angle t = tan(phi) that zeroes a_PQ, the smaller root for stability.
      const double theta = (a[Q][Q] - a[P][P]) / (2 * a[P][Q]);
      const double t =
          (theta >= 0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1));
      const double cs = 1 / std::sqrt(t * t + 1), sn = t * cs;
      for (int k = 0; k < 3; ++k) {  // A <- A J
        const double akp = a[k][P], akq = a[k][Q];
        a[k][P] = cs * akp - sn * akq, a[k][Q] = sn * akp + cs * akq;
      }
      for (int k = 0; k < 3; ++k) {  // A <- J^T A
        const double apk = a[P][k], aqk = a[Q][k];
        a[P][k] = cs * apk - sn * aqk, a[Q][k] = sn * apk + cs * aqk;
      }
      for (int k = 0; k < 3; ++k) {  // V <- V J
        const double vkp = v[k][P], vkq = v[k][Q];
        v[k][P] = cs * vkp - sn * vkq, v[k][Q] = sn * vkp + cs * vkq;
      }
    }
  }
  int order[3] = {0, 1, 2};
  std::sort(order, order + 3, [&](int i, int j) { return a[i][i] > a[j][j]; });
  SymEigen3 out;
  for (int k = 0; k < 3; ++k) {
    const int c = order[k];
    out.values[static_cast<std::size_t>(k)] = a[c][c];
    int big = 0;
    for (int r = 1; r < 3; ++r)
      if (std::fabs(v[r][c]) > std::fabs(v[big][c])) big = r;
    const double sign = v[big][c] < 0 ? -1.0 : 1.0;
    for (int r = 0; r < 3; ++r)
      out.vectors[static_cast<std::size_t>(k)][static_cast<std::size_t>(r)] = sign * v[r][c];
  }
  return out;
}

Structure structure(const Particles& p, const Bonds& b, const std::array<double, 3>& box,
                    const StructureParams& prm) {
  if (p.size() == 0) throw std::invalid_argument("structure: no particles");
  for (double side : box)
    if (!(side > 0))
      throw std::invalid_argument(fmt::format("structure: box side {:g} m is not positive", side));
  Structure s;
  s.box_m = box;
  s.n_particles = static_cast<std::int64_t>(p.size());
  std::vector<double> d(p.size());
  for (std::size_t a = 0; a < p.size(); ++a) d[a] = 2 * p.radius[a];
  s.d50_3_m = specimen::mass_quantile(d, 0.5);
  s.inner_margin_m = prm.inner_margin_d50 * s.d50_3_m;

  // ---- coordination numbers: bonds at each end, then means over the regions ----
  std::vector<std::int64_t> degree(p.size(), 0);
  for (std::size_t k = 0; k < b.size(); ++k)
    if (b.intact[k]) ++degree[b.i[k]], ++degree[b.j[k]], ++s.n_bonds;
  std::int64_t ends_inner = 0, ends_surface = 0;
  for (std::size_t a = 0; a < p.size(); ++a) {
    const bool inner = face_distance(p, a, box) >= s.inner_margin_m;
    (inner ? s.n_inner : s.n_surface) += 1;
    (inner ? ends_inner : ends_surface) += degree[a];
  }
  s.cn_overall = 2.0 * static_cast<double>(s.n_bonds) / static_cast<double>(s.n_particles);
  s.cn_inner = s.n_inner ? static_cast<double>(ends_inner) / static_cast<double>(s.n_inner) : 0.0;
  s.cn_surface =
      s.n_surface ? static_cast<double>(ends_surface) / static_cast<double>(s.n_surface) : 0.0;

  s.profile_y = density_profile(p, box, 1, prm.slab_d50 * s.d50_3_m);
  s.profile_z = density_profile(p, box, 2, prm.slab_d50 * s.d50_3_m);
  s.rdf = radial_distribution(p, box, s.d50_3_m, s.inner_margin_m, prm);
  s.gaps = gap_histogram(p, b, prm);

  // ---- fabric F = (1/N_b) sum n n^T (Oda 1982); n and -n give the same term ----
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (!b.intact[k]) continue;
    const Vec3 dv = p.pos(b.j[k]) - p.pos(b.i[k]);
    const Vec3 n = dv / norm(dv);
    const double c[3] = {n.x, n.y, n.z};
    for (std::size_t r = 0; r < 3; ++r)
      for (std::size_t q = 0; q < 3; ++q) s.fabric[r][q] += c[r] * c[q];
  }
  if (s.n_bonds > 0)
    for (auto& row : s.fabric)
      for (double& x : row) x /= static_cast<double>(s.n_bonds);
  s.fabric_eigen = symmetric_eigen(s.fabric);
  return s;
}

std::string structure_json(const Structure& s) {
  const Rdf& r = s.rdf;
  std::vector<double> r_d50(r.r_m.size());
  for (std::size_t k = 0; k < r_d50.size(); ++k) r_d50[k] = r.r_m[k] / s.d50_3_m;
  const GapHistogram& h = s.gaps;
  const auto& F = s.fabric;
  const auto& e = s.fabric_eigen;
  return fmt::format(
      "{{\n  \"d50_3_m\": {:.10g},\n  \"box_m\": {},\n  \"inner_margin_m\": {:.10g},\n"
      "  \"n_particles\": {},\n  \"n_particles_inner\": {},\n  \"n_particles_surface\": {},\n"
      "  \"n_bonds\": {},\n  \"coordination_number\": {:.10g},\n"
      "  \"coordination_number_inner\": {:.10g},\n  \"coordination_number_surface\": {:.10g},\n"
      "  \"density_profile_y\": {},\n  \"density_profile_z\": {},\n"
      "  \"rdf\": {{\"bin_m\": {:.10g}, \"r_max_m\": {:.10g}, \"centre_margin_m\": {:.10g}, "
      "\"n_centres\": {}, \"number_density_m3\": {:.10g},\n          \"r_m\": {},\n"
      "          \"r_d50\": {},\n          \"g\": {}}},\n"
      "  \"bond_gaps\": {{\"edges_m\": {}, \"counts\": {}, \"underflow\": {}, \"overflow\": {}, "
      "\"overlapping\": {}, \"mean_m\": {:.10g}, \"min_m\": {:.10g}, \"max_m\": {:.10g}, "
      "\"q10_m\": {:.10g}, \"q50_m\": {:.10g}, \"q90_m\": {:.10g}}},\n"
      "  \"fabric\": {{\"tensor\": [{}, {}, {}], \"eigenvalues\": {}, \"eigenvectors\": [{}, {}, "
      "{}]}}\n}}\n",
      s.d50_3_m, json_array3(s.box_m), s.inner_margin_m, s.n_particles, s.n_inner, s.n_surface,
      s.n_bonds, s.cn_overall, s.cn_inner, s.cn_surface, json_profile(s.profile_y),
      json_profile(s.profile_z), r.bin_m, r.r_max_m, r.centre_margin_m, r.n_centres,
      r.number_density_m3, json_array(r.r_m), json_array(r_d50), json_array(r.g),
      json_array(h.edges_m), json_array(h.counts), h.underflow, h.overflow, h.overlapping,
      h.mean_m, h.min_m, h.max_m, h.q10_m, h.q50_m, h.q90_m, json_array3(F[0]),
      json_array3(F[1]), json_array3(F[2]), json_array3(e.values), json_array3(e.vectors[0]),
      json_array3(e.vectors[1]), json_array3(e.vectors[2]));
}

std::string structure_text(const Structure& s, const std::string& in) {
  const auto [ymin, ymax] = min_max(s.profile_y.solid_fraction);
  const auto [zmin, zmax] = min_max(s.profile_z.solid_fraction);
  std::size_t peak = 0;
  for (std::size_t k = 1; k < s.rdf.g.size(); ++k)
    if (s.rdf.g[k] > s.rdf.g[peak]) peak = k;
  const auto& e = s.fabric_eigen.values;
  std::string t = fmt::format(
      "{}coordination number {:.4f} overall, {:.4f} inner ({} particles at least {:.4g} um = "
      "{:.3g} d50,3 from every face), {:.4f} surface ({} particles)\n",
      in, s.cn_overall, s.cn_inner, s.n_inner, s.inner_margin_m * 1e6,
      s.inner_margin_m / s.d50_3_m, s.cn_surface, s.n_surface);
  t += fmt::format("{}bond fabric <n n>: eigenvalues {:.4f} {:.4f} {:.4f}; F_xx F_yy F_zz = "
                   "{:.4f} {:.4f} {:.4f}\n",
                   in, e[0], e[1], e[2], s.fabric[0][0], s.fabric[1][1], s.fabric[2][2]);
  t += fmt::format("{}solid fraction in slabs: across y {:.4f} .. {:.4f} ({:.3g} um slabs), "
                   "across z {:.4f} .. {:.4f} ({:.3g} um)\n",
                   in, ymin, ymax, s.profile_y.slab_m * 1e6, zmin, zmax, s.profile_z.slab_m * 1e6);
  if (s.rdf.n_centres > 0)
    t += fmt::format("{}g(r) of the bulk ({} centres at least {:.4g} um from every face): highest "
                     "peak g = {:.3g} at r = {:.4g} um = {:.3f} d50,3\n",
                     in, s.rdf.n_centres, s.rdf.centre_margin_m * 1e6, s.rdf.g[peak],
                     s.rdf.r_m[peak] * 1e6, s.rdf.r_m[peak] / s.d50_3_m);
  else
    t += fmt::format("{}g(r): no particle lies {:.4g} um (r_max) from every face\n", in,
                     s.rdf.centre_margin_m * 1e6);
  t += fmt::format("{}bonded surface gaps: mean {:.4g} um, median {:.4g} um, range {:.4g} .. "
                   "{:.4g} um, {} of {} bonds physically overlapping\n",
                   in, s.gaps.mean_m * 1e6, s.gaps.q50_m * 1e6, s.gaps.min_m * 1e6,
                   s.gaps.max_m * 1e6, s.gaps.overlapping, s.n_bonds);
  return t;
}

}  // namespace flexdem
