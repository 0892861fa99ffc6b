#include "app/sweep_command.hpp"

#include "analysis/weibull.hpp"

#include "core/parallel.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <set>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "app/bend_command.hpp"
#include "app/interrupt.hpp"
#include "app/output_dir.hpp"
#include "app/plots.hpp"
#include "core/errors.hpp"
#include "core/version.hpp"
#include "io/checkpoint.hpp"
#include "io/config.hpp"
#include "io/json_writer.hpp"

namespace flexdem::app {

namespace {

std::string value_text(const toml::node& v) {
  if (const auto* i = v.as_integer()) return fmt::format("{}", i->get());
  if (const auto* d = v.as_floating_point()) {
    // Shortest text that reads back to the same double, in exponent form for large and small
    // magnitudes ("5e14", not "500000000000000"), for the table and the case directory names.
    const double x = d->get();
    const double ax = std::fabs(x);
    if (ax == 0 || (ax >= 1e-3 && ax < 1e5)) return fmt::format("{}", x);
    for (int p = 0; p <= 17; ++p) {
      std::string s = fmt::format("{:.{}e}", x, p);
      if (std::strtod(s.c_str(), nullptr) != x) continue;
      const auto e = s.find('e');
      std::string mant = s.substr(0, e), ex = s.substr(e + 1);
      if (ex[0] == '+') ex.erase(0, 1);
      const bool neg = ex[0] == '-';
      if (neg) ex.erase(0, 1);
      while (ex.size() > 1 && ex[0] == '0') ex.erase(0, 1);
      return mant + "e" + (neg ? "-" : "") + ex;
    }
    return fmt::format("{}", x);
  }
  if (const auto* b = v.as_boolean()) return b->get() ? "true" : "false";
  if (const auto* s = v.as_string()) return s->get();
  return {};
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return q + "\"";
}

// A directory-name-safe form of "key=value": the last segment of the key and the value with
// everything but [A-Za-z0-9.+-] dropped or replaced.
std::string slug(const std::string& key, const std::string& value) {
  std::string k = key.substr(key.find_last_of('.') == std::string::npos ? 0
                                                                         : key.find_last_of('.') + 1);
  std::string out = k + "-";
  for (char ch : value) {
    if (std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '+' || ch == '-')
      out += ch;
    else if (ch == '/')
      out += "_per_";
  }
  return out;
}

// The SI value of a swept key in a loaded config, or NaN for non-numeric keys ("auto" too).
double numeric_value(const cfg::Config& c, const std::string& key) {
  try {
    return c.real(key);
  } catch (const std::logic_error&) {
  }
  try {
    return static_cast<double>(c.integer(key));
  } catch (const std::logic_error&) {
  }
  return std::numeric_limits<double>::quiet_NaN();
}

struct CaseRow {
  std::vector<std::string> text;  // swept values as written
  std::vector<double> si;         // and in SI (NaN when not numeric)
  std::string dir;
  std::string status = "pending";
  BendResult r;
};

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

void write_tables(const std::string& out, const SweepSpec& spec, const std::string& sweep_path,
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

}  // namespace

SweepSpec read_sweep(const std::string& path) {
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw InputError(fmt::format("{}:{}:{}: {}", path, b.line, b.column, e.description()));
  }
  SweepSpec s;
  for (const auto& [k, v] : root) {
    const std::string key(k.str());
    if (key != "base" && key != "set" && key != "param")
      throw InputError(fmt::format("{}: unknown key '{}' (a sweep file has base, set and "
                                   "[[param]] tables; docs/sweep.md)",
                                   path, key));
  }
  const auto* base = root["base"].as_string();
  if (!base)
    throw InputError(fmt::format("{}: required key 'base' (the bending config every case starts "
                                 "from, relative to this file) is missing or not a string",
                                 path));
  std::string bp = base->get();
  const auto slash = path.find_last_of('/');
  if (!bp.empty() && bp[0] != '/' && slash != std::string::npos) bp = path.substr(0, slash + 1) + bp;
  s.base_path = bp;
  if (!std::filesystem::exists(bp))
    throw InputError(fmt::format("{}: key 'base' = \"{}\": no such file ({})", path, base->get(), bp));
  if (root.contains("set")) {
    const auto* arr = root["set"].as_array();
    if (!arr)
      throw InputError(fmt::format("{}: key 'set' must be a list of \"key=value\" strings", path));
    for (const auto& e : *arr) {
      const auto* str = e.as_string();
      if (!str || str->get().find('=') == std::string::npos)
        throw InputError(
            fmt::format("{}: key 'set' must be a list of \"key=value\" strings", path));
      s.set.push_back(str->get());
    }
  }
  const auto* params = root["param"].as_array();
  if (!params || params->empty())
    throw InputError(fmt::format("{}: no [[param]] table: a sweep needs at least one, e.g.\n"
                                 "  [[param]]\n  key = \"bond.kn\"\n  values = [1e14, 5e14, 1e15]",
                                 path));
  std::set<std::string> seen;
  for (std::size_t i = 0; i < params->size(); ++i) {
    const auto* t = (*params)[i].as_table();
    if (!t) throw InputError(fmt::format("{}: 'param' must be an array of tables ([[param]])", path));
    for (const auto& [k, v] : *t)
      if (k.str() != "key" && k.str() != "values")
        throw InputError(fmt::format("{}: param[{}]: unknown key '{}' (a [[param]] has key and "
                                     "values)",
                                     path, i, k.str()));
    SweepParam p;
    const auto* key = (*t)["key"].as_string();
    if (!key || key->get().empty())
      throw InputError(fmt::format("{}: param[{}]: required key 'key' (a bending-config key such "
                                   "as \"bond.kn\") is missing",
                                   path, i));
    p.key = key->get();
    if (!seen.insert(p.key).second)
      throw InputError(fmt::format("{}: param[{}]: key '{}' is swept twice", path, i, p.key));
    const auto* vals = (*t)["values"].as_array();
    if (!vals || vals->empty())
      throw InputError(fmt::format("{}: param[{}] ('{}'): 'values' must be a non-empty list", path,
                                   i, p.key));
    for (const auto& v : *vals) {
      const std::string txt = value_text(v);
      if (txt.empty())
        throw InputError(fmt::format("{}: param[{}] ('{}'): values must be numbers, strings or "
                                     "booleans",
                                     path, i, p.key));
      p.values.push_back(txt);
    }
    s.params.push_back(std::move(p));
  }
  return s;
}

std::vector<std::vector<std::size_t>> sweep_cases(const SweepSpec& spec) {
  std::vector<std::vector<std::size_t>> out{{}};
  for (const auto& p : spec.params) {
    std::vector<std::vector<std::size_t>> next;
    for (const auto& prefix : out)
      for (std::size_t v = 0; v < p.values.size(); ++v) {
        auto c = prefix;
        c.push_back(v);
        next.push_back(std::move(c));
      }
    out = std::move(next);
  }
  return out;
}

int sweep_command(const SweepOptions& opt) {
  install_interrupt_handlers();
  const SweepSpec spec = read_sweep(opt.config_path);
  const auto cases = sweep_cases(spec);
  // Every case's config is loaded (and so checked) before any case runs.
  std::vector<std::vector<std::string>> case_overrides;
  std::vector<CaseRow> rows;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    std::vector<std::string> ov = spec.set;
    CaseRow row;
    std::string name = fmt::format("case{:02d}", i + 1);
    for (std::size_t k = 0; k < spec.params.size(); ++k) {
      const std::string& v = spec.params[k].values[cases[i][k]];
      ov.push_back(spec.params[k].key + "=" + v);
      row.text.push_back(v);
      name += "_" + slug(spec.params[k].key, v);
    }
    ov.insert(ov.end(), opt.overrides.begin(), opt.overrides.end());
    BendOptions bo;
    bo.config_path = spec.base_path;
    bo.overrides = ov;
    cfg::Config c = [&] {
      try {
        return load_bend_config(bo);
      } catch (const cfg::ConfigError& e) {
        throw InputError(fmt::format("{}: case {} ({}): {}", opt.config_path, i + 1, name, e.what()));
      }
    }();
    for (const auto& p : spec.params) row.si.push_back(numeric_value(c, p.key));
    row.dir = name;
    rows.push_back(std::move(row));
    case_overrides.push_back(std::move(ov));
  }
  fmt::print("flexdem sweep: {} case(s) from {} on base config {}\n", cases.size(),
             opt.config_path, spec.base_path);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    std::string desc;
    for (std::size_t k = 0; k < spec.params.size(); ++k)
      desc += fmt::format("{}{} = {}", k ? ", " : "", spec.params[k].key, rows[i].text[k]);
    fmt::print("  {:2d}  {}  ->  {}/\n", i + 1, desc, rows[i].dir);
  }
  if (opt.dry_run) return 0;
  const std::string out = opt.out_dir;
  if (!opt.resume) {
    prepare_output_dir(opt.out_dir, opt.force);
    // What `flexdem resume DIR` needs to continue the sweep: the sweep file and the --set list.
    std::string how = std::filesystem::absolute(opt.config_path).string() + "\n";
    for (const auto& o : opt.overrides) how += o + "\n";
    write_text_atomic(out + "/sweep.resume", how);
  }
  write_tables(out, spec, opt.config_path, rows);

  // Specimens: cases whose generator config and generator overrides agree share one specimen.
  std::map<std::string, std::string> specimens;  // signature -> specimen file
  int failures = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    fmt::print("\n==== sweep case {}/{}: {} ====\n", i + 1, rows.size(), rows[i].dir);
    BendOptions bo;
    bo.config_path = spec.base_path;
    bo.overrides = case_overrides[i];
    try {
      cfg::Config c = load_bend_config(bo);
      if (c.string("specimen.source") == "generate") {
        const std::string gen = std::filesystem::absolute(
            cfg::required_path(c, "specimen.generator", "specimen.source = \"generate\"")).string();
        std::string sig = gen;
        for (const auto& g : c.string_list("specimen.generator_set")) sig += "\n" + g;
        // The bend config's own seed seeds the generation too (after generator_set).
        if (c.present("seed")) sig += fmt::format("\nseed={}", c.integer("seed"));
        auto it = specimens.find(sig);
        if (it == specimens.end()) {
          const std::string sdir = fmt::format("{}/specimen{:02d}", out, specimens.size() + 1);
          const std::string file = sdir + "/specimen.state";
          if (opt.resume && std::filesystem::exists(file)) {
            it = specimens.emplace(sig, std::filesystem::absolute(file).string()).first;
          } else {
            fmt::print("generating the specimen for this and every case that shares it: {}/\n",
                       sdir);
            it = specimens.emplace(sig, std::filesystem::absolute(
                                            generate_specimen_for(c, sdir, opt.command_line,
                                                                  opt.resume))
                                            .string()).first;
          }
        }
        bo.overrides.push_back("specimen.source=file");
        bo.overrides.push_back("specimen.file=" + it->second);
        c = load_bend_config(bo);
      }
      const std::string cdir = out + "/" + rows[i].dir;
      if (opt.resume && std::filesystem::exists(cdir + "/result.json")) {
        rows[i].r = read_bend_result(cdir + "/result.json");
        fmt::print("finished before: E = {:.4g} GPa\n", rows[i].r.E_Pa * 1e-9);
      } else if (opt.resume && std::filesystem::exists(cdir + "/checkpoint.bin")) {
        const io::CheckpointReader r = io::CheckpointReader::read(cdir + "/checkpoint.bin");
        const cfg::Config cc =
            cfg::Config::from_file(cdir + "/config.resolved.toml", bend_schema(), opt.overrides);
        rows[i].r = run_bend(cc, cdir, true, opt.command_line + fmt::format(" (case {})", i + 1),
                             &r);
      } else {
        rows[i].r = run_bend(c, cdir, true, opt.command_line + fmt::format(" (case {})", i + 1));
      }
      rows[i].status = "ok";
    } catch (const Interrupted& e) {
      // The sweep as a whole resumes from its own directory: an explicit case from its
      // checkpoint, a static one (which keeps none) anew.
      write_tables(out, spec, opt.config_path, rows);
      if (!e.checkpointed)
        throw Interrupted(
            e.signal, out, e.step,
            fmt::format("in case {} of {} ({}/{}), increment {} of its static solve. The static "
                        "solver keeps no checkpoint, so resuming solves this case anew; the "
                        "cases finished before it are in {}/sweep.csv. Continue with: flexdem "
                        "resume {}",
                        i + 1, rows.size(), out, rows[i].dir, e.step, out, out));
      throw Interrupted(e.signal, out, e.step);
    } catch (const NumericalError& e) {
      // A blow-up ends this case, not the sweep: the other cases are still worth having.
      rows[i].status = fmt::format("failed: {}", e.what());
      ++failures;
      fmt::print(stderr, "flexdem sweep: case {} failed: {}\n", i + 1, e.what());
    }
    write_tables(out, spec, opt.config_path, rows);
  }
  const bool plotted = run_plot_script("plot_sweep.py", {out});
  fmt::print("\nflexdem sweep: {} case(s), {} failed. Results: {}/sweep.csv, {}/sweep.md{}\n",
             rows.size(), failures, out, out,
             plotted ? fmt::format("; plots: {}/force_displacement_all.png and {}/E_vs_*.png", out, out)
                     : "");
  return failures ? 5 : 0;
}

}  // namespace flexdem::app
