#include "app/sweep_file.hpp"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "core/errors.hpp"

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

}  // namespace flexdem::app
