#include "app/sweep_command.hpp"

#include <cctype>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>

#include <fmt/format.h>

#include "app/bend_command.hpp"
#include "app/bend_config.hpp"
#include "app/generated_specimen.hpp"
#include "app/interrupt.hpp"
#include "app/output_dir.hpp"
#include "app/plots.hpp"
#include "app/sweep_file.hpp"
#include "app/sweep_tables.hpp"
#include "core/errors.hpp"
#include "io/checkpoint.hpp"
#include "io/config.hpp"

namespace flexdem::app {

namespace {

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

}  // namespace

int sweep_command(const SweepOptions& opt) {
  install_interrupt_handlers();
  const SweepSpec spec = read_sweep(opt.config_path);
  const auto cases = sweep_cases(spec);
  // Every case's config is loaded (and so checked) before any case runs.
  std::vector<std::vector<std::string>> case_overrides;
  // Cases that differ in their strengths alone (the strength.* keys, and the seed where the
  // specimen is read from a file, so that it seeds the strengths only) share the equilibria of a
  // static run to fracture before its first break (quasi_static/elastic_path.hpp).
  std::vector<std::string> path_keys;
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
    std::string key = spec.base_path;
    const bool from_file = c.string("specimen.source") == "file";
    for (const std::string& o : ov)
      if (o.rfind("strength.", 0) != 0 && !(from_file && o.rfind("seed=", 0) == 0)) key += "\n" + o;
    path_keys.push_back(key);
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
  write_sweep_tables(out, spec, opt.config_path, rows);

  // Specimens: cases whose generator config and generator overrides agree share one specimen.
  std::map<std::string, std::string> specimens;  // signature -> specimen file
  std::map<std::string, int> path_uses;          // path key -> cases still to run with it
  for (const std::string& k : path_keys) ++path_uses[k];
  std::map<std::string, std::shared_ptr<quasi_static::ElasticPath>> paths;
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
        std::shared_ptr<quasi_static::ElasticPath>& path = paths[path_keys[i]];
        if (!path && path_uses[path_keys[i]] > 1) path = std::make_shared<quasi_static::ElasticPath>();
        rows[i].r = run_bend(c, cdir, true, opt.command_line + fmt::format(" (case {})", i + 1),
                             nullptr, false, path);
      }
      rows[i].status = "ok";
    } catch (const Interrupted& e) {
      // The sweep as a whole resumes from its own directory: an explicit case from its
      // checkpoint, a static one (which keeps none) anew.
      write_sweep_tables(out, spec, opt.config_path, rows);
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
    // A path no case still to run shares is let go.
    if (--path_uses[path_keys[i]] == 0) paths.erase(path_keys[i]);
    write_sweep_tables(out, spec, opt.config_path, rows);
  }
  const bool plotted = run_plot_script("plot_sweep.py", {out});
  fmt::print("\nflexdem sweep: {} case(s), {} failed. Results: {}/sweep.csv, {}/sweep.md{}\n",
             rows.size(), failures, out, out,
             plotted ? fmt::format("; plots: {}/force_displacement_all.png and {}/E_vs_*.png", out, out)
                     : "");
  return failures ? 5 : 0;
}

}  // namespace flexdem::app
