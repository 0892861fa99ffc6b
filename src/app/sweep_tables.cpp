#include "app/sweep_tables.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "analysis/weibull.hpp"
#include "app/output_dir.hpp"
#include "core/version.hpp"
#include "io/json_writer.hpp"

namespace flexdem::app {

namespace {

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return q + "\"";
}

/// The flexural strengths of the finished fracture cases, ranked, with their Weibull fit (ASTM
/// C1239: maximum likelihood, unbiased modulus, 90 % bounds; analysis/weibull.hpp), for sweep.md;
/// also written to DIR/weibull.json for the probability plot.
std::string weibull_section(const std::vector<CaseRow>& rows, const std::string& out) {
  std::vector<std::pair<double, std::size_t>> s;
  for (std::size_t i = 0; i < rows.size(); ++i)
    if (rows[i].status == "ok" && rows[i].r.fracture && rows[i].r.flexural_strength_Pa > 0)
      s.push_back({rows[i].r.flexural_strength_Pa, i + 1});
  std::sort(s.begin(), s.end());
  std::string md = "\n## Flexural strength\n\n| rank | case | sigma_f (MPa) | F_max (mN) | broken "
                   "bonds | P_f = (rank - 0.5)/N |\n|---|---|---|---|---|---|\n";
  for (std::size_t k = 0; k < s.size(); ++k) {
    const BendResult& r = rows[s[k].second - 1].r;
    md += fmt::format("| {} | {} | {:.4g} | {:.4g} | {} | {:.3f} |\n", k + 1, s[k].second,
                      s[k].first * 1e-6, r.F_max_N * 1e3, r.n_broken_bonds,
                      weibull_plot_probability(k + 1, s.size()));
  }
  std::vector<double> v;
  for (const auto& e : s) v.push_back(e.first);
  double mean = 0;
  for (double x : v) mean += x / static_cast<double>(v.size());
  double sd = 0;
  for (double x : v) sd += (x - mean) * (x - mean);
  sd = v.size() > 1 ? std::sqrt(sd / static_cast<double>(v.size() - 1)) : 0.0;
  md += fmt::format("\nMean {:.4g} MPa, standard deviation {:.3g} MPa over {} cases.\n",
                    mean * 1e-6, sd * 1e-6, v.size());
  io::JsonObject json;
  json.integer("n", v.size());
  bool fitted = false;
  try {
    const WeibullFit f = weibull_fit(v, 0.9);
    fitted = true;
    md += fmt::format(
        "\nWeibull fit (maximum likelihood as in ASTM C1239, 90 % confidence bounds): modulus m = "
        "{:.3g} ({:.3g} to {:.3g}), unbiased {:.3g}; characteristic strength sigma_0 = {:.4g} MPa "
        "({:.4g} to {:.4g} MPa). The bounds come from the pivots of Thoman, Bain and Antle "
        "(1969), computed by Monte Carlo for N = {}.\n",
        f.m, f.m_lower, f.m_upper, f.m_unbiased, f.sigma0_Pa * 1e-6, f.sigma0_lower_Pa * 1e-6,
        f.sigma0_upper_Pa * 1e-6, v.size());
    json.real("m", f.m, 10).real("m_lower", f.m_lower, 10).real("m_upper", f.m_upper, 10);
    json.real("m_unbiased", f.m_unbiased, 10).real("sigma0_Pa", f.sigma0_Pa, 10);
    json.real("sigma0_lower_Pa", f.sigma0_lower_Pa, 10);
    json.real("sigma0_upper_Pa", f.sigma0_upper_Pa, 10).real("confidence", 0.9, 10);
  } catch (const std::invalid_argument& e) {
    md += fmt::format("\nNo Weibull fit: {}.\n", e.what());
  }
  json.reals("strengths_Pa", v, 10);
  if (fitted || !v.empty()) write_text_atomic(out + "/weibull.json", json.str());
  return md;
}

}  // namespace

void write_sweep_tables(const std::string& out, const SweepSpec& spec, const std::string& sweep_path,
                  const std::vector<CaseRow>& rows) {
  // With bond failure on in any finished case, the fracture columns and the Weibull statistics
  // of the flexural strength (docs/failure.md) are added.
  const bool fracture = std::any_of(rows.begin(), rows.end(), [](const CaseRow& c) {
    return c.status == "ok" && c.r.fracture;
  });
  std::string csv = "case,dir";
  for (const auto& p : spec.params) csv += "," + p.key + "," + p.key + "_SI";
  csv += ",E_Pa,E_std_err_Pa,E_voigt_Pa,fit_r2,slope_N_per_m,kinetic_to_elastic_max,quasi_static,"
         "test,a_over_L,v_load_m_per_s,kn_N_per_m3,kt_N_per_m3,dt_s,density_scale,steps,"
         "wall_time_s,";
  if (fracture)
    csv += "F_max_N,flexural_strength_Pa,strain_at_peak,n_broken_bonds,work_of_fracture_J_per_m2,";
  csv += "status\n";
  std::string md = fmt::format("# flexdem sweep\n\nSweep file: `{}` (base config `{}`)", sweep_path,
                               spec.base_path);
  if (!spec.set.empty()) {
    md += "; for every case:";
    for (const auto& s : spec.set) md += fmt::format(" `{}`", s);
  }
  md += fmt::format(".\nflexdem {} (commit {}).\n\n| case |", version(), git_commit());
  for (const auto& p : spec.params) md += fmt::format(" {} |", p.key);
  md += " E (GPa) | ± (GPa) | E_voigt (GPa) | E / E_voigt | fit r² | kinetic/elastic max | "
        "quasi-static | steps | wall (s) |\n|---|";
  for (std::size_t k = 0; k < spec.params.size(); ++k) md += "---|";
  md += "---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const CaseRow& c = rows[i];
    const BendResult& r = c.r;
    const bool ok = c.status == "ok";
    csv += fmt::format("{},{}", i + 1, csv_field(c.dir));
    for (std::size_t k = 0; k < c.text.size(); ++k)
      csv += fmt::format(",{},{:.10g}", csv_field(c.text[k]), c.si[k]);
    if (ok) {
      csv += fmt::format(",{:.10g},{:.6g},{:.10g},{:.8g},{:.10g},{:.6g},{},{}-point,{:.6g},{:.10g},"
                         "{:.10g},{:.10g},{:.10g},{:.6g},{},{:.3f},",
                         r.E_Pa, r.E_std_err_Pa, r.E_voigt_Pa, r.fit_r2, r.slope_N_per_m,
                         r.kinetic_to_elastic_max, r.quasi_static ? "true" : "false",
                         r.three_point ? 3 : 4, r.a_m / r.span_m, r.v_load_m_per_s, r.kn_N_per_m3,
                         r.kt_N_per_m3, r.dt_s, r.density_scale, r.steps, r.wall_time_s);
      if (fracture && r.fracture)
        csv += fmt::format("{:.10g},{:.10g},{:.10g},{},{:.10g},", r.F_max_N,
                           r.flexural_strength_Pa, r.strain_at_peak, r.n_broken_bonds,
                           r.work_of_fracture_J_per_m2);
      else if (fracture)
        csv += ",,,,,";
      csv += "ok\n";
    } else {
      csv += std::string(fracture ? 22 : 17, ',') + csv_field(c.status) + "\n";
    }
    md += fmt::format("| {} |", i + 1);
    for (const auto& t : c.text) md += fmt::format(" {} |", t);
    if (ok)
      md += fmt::format(" {:.4g} | {:.2g} | {:.4g} | {:.3f} | {:.5f} | {:.2g} | {} | {} | {:.1f} |\n",
                        r.E_Pa * 1e-9, r.E_std_err_Pa * 1e-9, r.E_voigt_Pa * 1e-9,
                        r.E_Pa / r.E_voigt_Pa, r.fit_r2, r.kinetic_to_elastic_max,
                        r.quasi_static ? "yes" : "**no**", r.steps, r.wall_time_s);
    else
      md += fmt::format(" {} |||||||||\n", c.status);
  }
  // E against a single swept numeric key: the linear fit a physicist reads first (E = alpha kn +
  // beta for kn, a constant for the speed).
  if (spec.params.size() == 1) {
    std::vector<double> x, y;
    for (const auto& c : rows)
      if (c.status == "ok" && std::isfinite(c.si[0])) x.push_back(c.si[0]), y.push_back(c.r.E_Pa);
    if (x.size() >= 2 && *std::max_element(x.begin(), x.end()) > *std::min_element(x.begin(), x.end())) {
      const double n = static_cast<double>(x.size());
      double mx = 0, my = 0;
      for (std::size_t k = 0; k < x.size(); ++k) mx += x[k] / n, my += y[k] / n;
      double sxx = 0, sxy = 0, syy = 0;
      for (std::size_t k = 0; k < x.size(); ++k)
        sxx += (x[k] - mx) * (x[k] - mx), sxy += (x[k] - mx) * (y[k] - my),
            syy += (y[k] - my) * (y[k] - my);
      const double alpha = sxy / sxx, beta = my - alpha * mx;
      const double r2 = syy > 0 ? sxy * sxy / (sxx * syy) : 1.0;
      const double ymin = *std::min_element(y.begin(), y.end());
      const double ymax = *std::max_element(y.begin(), y.end());
      md += fmt::format("\nLeast-squares line over the cases: E = alpha * {} + beta with alpha = "
                        "{:.6g} Pa per SI unit, beta = {:.4g} GPa, r² = {:.6f}. E spans {:.4g} to "
                        "{:.4g} GPa ({:+.2f} % of the mean).\n",
                        spec.params[0].key, alpha, beta * 1e-9, r2, ymin * 1e-9, ymax * 1e-9,
                        100 * (ymax - ymin) / my);
    }
  }
  if (fracture) md += weibull_section(rows, out);
  write_text_atomic(out + "/sweep.csv", csv);
  write_text_atomic(out + "/sweep.md", md);
}

}  // namespace flexdem::app
