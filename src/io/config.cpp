#include "io/config.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <sstream>

#include <toml++/toml.h>

namespace flexdem::cfg {
namespace {

// ---------------------------------------------------------------------------------------------
// Paths

// One dotted segment: "radius", "cylinder[]" (schema: array of tables) or "cylinder[2]".
struct Segment {
  std::string name;
  bool marker = false;               // "[]"
  std::optional<std::size_t> index;  // "[N]"
};

bool is_bare_key(std::string_view s) {
  if (s.empty()) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  });
}

// Splits "a.b[2].c" / "a.b[].c" into segments; nullopt if malformed. Names are TOML bare keys,
// which is all a schema may use, so no quoting is needed.
std::optional<std::vector<Segment>> parse_path(std::string_view path) {
  std::vector<Segment> out;
  if (path.empty()) return out;
  std::size_t pos = 0;
  while (true) {
    const std::size_t dot = path.find('.', pos);
    std::string_view part = path.substr(pos, dot == std::string_view::npos ? dot : dot - pos);
    Segment seg;
    if (const std::size_t br = part.find('['); br != std::string_view::npos) {
      if (!part.ends_with(']')) return std::nullopt;
      const std::string_view inside = part.substr(br + 1, part.size() - br - 2);
      if (inside.empty()) {
        seg.marker = true;
      } else {
        std::size_t idx = 0;
        const auto [end, ec] = std::from_chars(inside.data(), inside.data() + inside.size(), idx);
        if (ec != std::errc{} || end != inside.data() + inside.size()) return std::nullopt;
        seg.index = idx;
      }
      part = part.substr(0, br);
    }
    if (!is_bare_key(part)) return std::nullopt;
    seg.name = std::string(part);
    out.push_back(std::move(seg));
    if (dot == std::string_view::npos) break;
    pos = dot + 1;
  }
  return out;
}

// Schema path of parsed segments: indices become "[]".
std::string schema_path_of(const std::vector<Segment>& segs) {
  std::string out;
  for (const Segment& s : segs) {
    if (!out.empty()) out += '.';
    out += s.name;
    if (s.marker || s.index) out += "[]";
  }
  return out;
}

// Concrete path of parsed segments with normalised indices ("c[02]" -> "c[2]").
std::string concrete_path_of(const std::vector<Segment>& segs) {
  std::string out;
  for (const Segment& s : segs) {
    if (!out.empty()) out += '.';
    out += s.name;
    if (s.index) out += "[" + std::to_string(*s.index) + "]";
  }
  return out;
}

std::string join(std::string_view parent, std::string_view name) {
  if (parent.empty()) return std::string(name);
  return std::string(parent) + "." + std::string(name);
}

std::string parent_of(std::string_view path) {
  const std::size_t dot = path.rfind('.');
  return dot == std::string_view::npos ? std::string() : std::string(path.substr(0, dot));
}

std::string leaf_of(std::string_view path) {
  const std::size_t dot = path.rfind('.');
  return std::string(dot == std::string_view::npos ? path : path.substr(dot + 1));
}

std::string strip_marker(std::string_view name) {
  return std::string(name.ends_with("[]") ? name.substr(0, name.size() - 2) : name);
}

// "body[0].mesh" -> "body.mesh": TOML headers name arrays of tables without indices (a header
// always refers to the most recent element).
std::string without_brackets(std::string_view path) {
  std::string out;
  bool inside = false;
  for (char c : path) {
    if (c == '[') inside = true;
    if (!inside) out += c;
    if (c == ']') inside = false;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Formatting

// Shortest text that reads back to the same double (std::to_chars guarantees the round trip).
std::string shortest(double v) {
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc{} ? std::string(buf, end) : std::string("?");
}

// As shortest() but always a TOML float: "3" would read back as an integer.
std::string toml_float(double v) {
  std::string s = shortest(v);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string quoted(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\b':
        out += "\\b";
        break;
      case '\f':
        out += "\\f";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string unit_suffix(Dim d) {
  return d == Dim::none ? std::string() : " " + std::string(si_unit(d));
}

// A TOML node as the user wrote it, for messages: "31 um" keeps its quotes, arrays are listed.
std::string describe(const toml::node& n) {
  if (const auto* s = n.as_string()) return quoted(s->get());
  if (const auto* i = n.as_integer()) return std::to_string(i->get());
  if (const auto* f = n.as_floating_point()) return shortest(f->get());
  if (const auto* b = n.as_boolean()) return b->get() ? "true" : "false";
  if (const auto* a = n.as_array()) {
    std::string out = "[";
    for (std::size_t i = 0; i < a->size(); ++i) {
      if (i > 0) out += ", ";
      out += describe(*a->get(i));
    }
    return out + "]";
  }
  if (n.is_table()) return "a table";
  std::ostringstream os;  // dates and times
  n.visit([&os](const auto& v) { os << v; });
  return os.str();
}

// A value in SI; `toml` selects TOML syntax (floats always look like floats).
std::string format_value(const Value& v, bool toml) {
  const auto num = [toml](double d) { return toml ? toml_float(d) : shortest(d); };
  const auto list = [](const auto& items, const auto& fmt) {
    std::string out = "[";
    bool first = true;
    for (const auto& x : items) {
      if (!first) out += ", ";
      first = false;
      out += fmt(x);
    }
    return out + "]";
  };
  const auto int_text = [](std::int64_t i) { return std::to_string(i); };
  const auto str_text = [](const std::string& s) { return quoted(s); };
  return std::visit(
      [&](const auto& x) -> std::string {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, double>) return num(x);
        if constexpr (std::is_same_v<T, std::int64_t>) return int_text(x);
        if constexpr (std::is_same_v<T, bool>) return x ? "true" : "false";
        if constexpr (std::is_same_v<T, std::string>) return str_text(x);
        if constexpr (std::is_same_v<T, Real3> || std::is_same_v<T, std::vector<double>>) {
          return list(x, num);
        }
        if constexpr (std::is_same_v<T, Int3>) return list(x, int_text);
        if constexpr (std::is_same_v<T, std::vector<std::string>>) return list(x, str_text);
        if constexpr (std::is_same_v<T, Auto>) return "\"auto\"";
      },
      v);
}

std::string with_article(Dim d) {
  const std::string_view name = dim_name(d);
  const bool vowel = std::string_view("aeiou").find(name.front()) != std::string_view::npos;
  return std::string(vowel ? "an " : "a ") + std::string(name);
}

// What a real-valued key accepts, for "expected ..." messages.
std::string expected_real(Dim d) {
  if (d == Dim::none) return "a number";
  return with_article(d) + " (a number in " + std::string(si_unit(d)) +
         " or a string with a unit: " + accepted_units(d) + ")";
}

std::string expected_text(const KeySpec& k) {
  switch (k.type) {
    case Type::real:
      return "expected " + expected_real(k.dim);
    case Type::real_or_auto:
      return "expected " + expected_real(k.dim) + " or \"auto\"";
    case Type::integer:
      return "expected an integer";
    case Type::boolean:
      return "expected true or false";
    case Type::string:
      return "expected a string";
    case Type::vec3:
      return "expected an array of 3 numbers" +
             (k.dim == Dim::none
                  ? std::string()
                  : " (in " + std::string(si_unit(k.dim)) + ", or strings with units)");
    case Type::int3:
      return "expected an array of 3 integers";
    case Type::real_list:
      return "expected an array of numbers" +
             (k.dim == Dim::none
                  ? std::string()
                  : " (in " + std::string(si_unit(k.dim)) + ", or strings with units)");
    case Type::string_list:
      return "expected an array of strings";
  }
  return "unexpected type";
}

// The bound that `v` violates, as "must be > 0 m"; nullopt if in range.
std::optional<std::string> range_violation(double v, const KeySpec& k) {
  const std::string unit = unit_suffix(k.dim);
  if (k.min && (k.min_exclusive ? !(v > *k.min) : !(v >= *k.min))) {
    return std::string("must be ") + (k.min_exclusive ? "> " : ">= ") + shortest(*k.min) + unit;
  }
  if (k.max && (k.max_exclusive ? !(v < *k.max) : !(v <= *k.max))) {
    return std::string("must be ") + (k.max_exclusive ? "< " : "<= ") + shortest(*k.max) + unit;
  }
  return std::nullopt;
}

std::string choices_text(const std::vector<std::string>& choices) {
  std::string out;
  for (const std::string& c : choices) {
    if (!out.empty()) out += ", ";
    out += quoted(c);
  }
  return out;
}

bool is_choice(const std::string& s, const KeySpec& k) {
  return k.choices.empty() || std::find(k.choices.begin(), k.choices.end(), s) != k.choices.end();
}

// Integral value of an integer node, or of a float node holding an exact integer ("1e6" steps).
std::optional<std::int64_t> as_int(const toml::node& n) {
  if (const auto* i = n.as_integer()) return i->get();
  if (const auto* f = n.as_floating_point()) {
    const double d = f->get();
    // 2^63 is exactly representable; anything in [-2^63, 2^63) converts without overflow.
    if (std::isfinite(d) && d == std::trunc(d) && d >= -9223372036854775808.0 &&
        d < 9223372036854775808.0) {
      return static_cast<std::int64_t>(d);
    }
  }
  return std::nullopt;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// Writes schema path `candidate` with the indices of the concrete path `like`, so a suggestion
// for a typo inside cylinder[1] reads "cylinder[1].radius". Unmatched arrays get [0].
std::string instantiate(const std::string& candidate, std::string_view like) {
  const auto cand = parse_path(candidate);
  const auto ref = parse_path(like);
  if (!cand) return candidate;
  std::string out;
  bool matching = ref.has_value();
  for (std::size_t i = 0; i < cand->size(); ++i) {
    const Segment& s = (*cand)[i];
    if (!out.empty()) out += '.';
    out += s.name;
    matching = matching && i < ref->size() && (*ref)[i].name == s.name;
    if (s.marker) {
      out += "[" + std::to_string(matching && (*ref)[i].index ? *(*ref)[i].index : 0) + "]";
    }
  }
  return out;
}

void check_default(const KeySpec& k) {
  if (!k.default_value) return;
  const Value& v = *k.default_value;
  const auto bad = [&k](const std::string& why) {
    throw std::logic_error("schema: default of '" + k.path + "' " + why);
  };
  const auto check_num = [&](double d) {
    if (auto why = range_violation(d, k)) bad("is out of range: " + *why);
  };
  const auto check_str = [&](const std::string& s) {
    if (!is_choice(s, k)) bad(quoted(s) + " is not one of " + choices_text(k.choices));
  };
  std::visit(
      [&](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, double>) check_num(x);
        if constexpr (std::is_same_v<T, std::int64_t>) check_num(static_cast<double>(x));
        if constexpr (std::is_same_v<T, std::string>) check_str(x);
        if constexpr (std::is_same_v<T, Real3> || std::is_same_v<T, std::vector<double>>) {
          for (double d : x) check_num(d);
        }
        if constexpr (std::is_same_v<T, Int3>) {
          for (std::int64_t i : x) check_num(static_cast<double>(i));
        }
        if constexpr (std::is_same_v<T, std::vector<std::string>>) {
          for (const std::string& s : x) check_str(s);
        }
      },
      v);
}

bool is_numeric(Type t) {
  return t == Type::real || t == Type::real_or_auto || t == Type::integer || t == Type::vec3 ||
         t == Type::int3 || t == Type::real_list;
}

std::string md_escape(std::string_view s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += '\\';
    out += c == '\n' ? ' ' : c;
  }
  return out;
}

// "[lattice]", "[[cylinder]]", "[[body.mesh]]": how a table is written in TOML.
std::string toml_header(const TableSpec& t) {
  const std::string name = without_brackets(t.path);
  return t.is_array() ? "[[" + name + "]]" : "[" + name + "]";
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Schema

std::string_view type_name(Type t) {
  switch (t) {
    case Type::real:
      return "real";
    case Type::integer:
      return "integer";
    case Type::boolean:
      return "boolean";
    case Type::string:
      return "string";
    case Type::real_or_auto:
      return "real or \"auto\"";
    case Type::vec3:
      return "vec3";
    case Type::int3:
      return "int3";
    case Type::real_list:
      return "list of reals";
    case Type::string_list:
      return "list of strings";
  }
  return "?";
}

KeySpec& KeyBuilder::spec() {
  return schema_->keys_[index_];
}

KeyBuilder& KeyBuilder::required() {
  if (spec().default_value) {
    throw std::logic_error("schema: key '" + spec().path +
                           "' cannot be required and have a default");
  }
  spec().required = true;
  return *this;
}

KeyBuilder& KeyBuilder::gt(double bound) {
  if (!is_numeric(spec().type))
    throw std::logic_error("schema: range on non-numeric '" + spec().path + "'");
  spec().min = bound;
  spec().min_exclusive = true;
  return *this;
}

KeyBuilder& KeyBuilder::ge(double bound) {
  gt(bound);
  spec().min_exclusive = false;
  return *this;
}

KeyBuilder& KeyBuilder::lt(double bound) {
  if (!is_numeric(spec().type))
    throw std::logic_error("schema: range on non-numeric '" + spec().path + "'");
  spec().max = bound;
  spec().max_exclusive = true;
  return *this;
}

KeyBuilder& KeyBuilder::le(double bound) {
  lt(bound);
  spec().max_exclusive = false;
  return *this;
}

KeyBuilder& KeyBuilder::choices(std::vector<std::string> allowed) {
  if (spec().type != Type::string && spec().type != Type::string_list) {
    throw std::logic_error("schema: choices on non-string key '" + spec().path + "'");
  }
  spec().choices = std::move(allowed);
  return *this;
}

KeyBuilder& KeyBuilder::doc(std::string text) {
  spec().doc = std::move(text);
  return *this;
}

KeyBuilder& KeyBuilder::def(std::initializer_list<double> v) {
  return def(Value(std::vector<double>(v)));
}

KeyBuilder& KeyBuilder::def(std::initializer_list<std::string_view> v) {
  return def(Value(std::vector<std::string>(v.begin(), v.end())));
}

KeyBuilder& KeyBuilder::def(Value v) {
  KeySpec& k = spec();
  if (k.required) {
    throw std::logic_error("schema: key '" + k.path + "' cannot be required and have a default");
  }
  // Bring the default to the alternative the key's type uses, so getters never need to convert.
  const auto reals = [](const Value& x) -> std::optional<std::vector<double>> {
    if (const auto* r3 = std::get_if<Real3>(&x)) return std::vector<double>(r3->begin(), r3->end());
    if (const auto* vd = std::get_if<std::vector<double>>(&x)) return *vd;
    return std::nullopt;
  };
  std::optional<Value> out;
  switch (k.type) {
    case Type::real:
    case Type::real_or_auto:
      if (std::holds_alternative<double>(v)) out = v;
      if (const auto* i = std::get_if<std::int64_t>(&v)) out = static_cast<double>(*i);
      if (std::holds_alternative<Auto>(v) && k.type == Type::real_or_auto) out = v;
      if (const auto* s = std::get_if<std::string>(&v)) {
        if (*s == "auto" && k.type == Type::real_or_auto) {
          out = Auto{};
        } else {
          try {
            out = parse_quantity(*s, k.dim);
          } catch (const UnitError& e) {
            throw std::logic_error("schema: default of '" + k.path + "': " + e.what());
          }
        }
      }
      break;
    case Type::integer:
      if (std::holds_alternative<std::int64_t>(v)) out = v;
      break;
    case Type::boolean:
      if (std::holds_alternative<bool>(v)) out = v;
      break;
    case Type::string:
      if (std::holds_alternative<std::string>(v)) out = v;
      break;
    case Type::vec3:
      if (auto r = reals(v); r && r->size() == 3) out = Real3{(*r)[0], (*r)[1], (*r)[2]};
      break;
    case Type::int3:
      if (std::holds_alternative<Int3>(v)) out = v;
      if (auto r = reals(v); r && r->size() == 3) {
        Int3 ints{};
        bool integral = true;
        for (std::size_t i = 0; i < 3; ++i) {
          integral = integral && std::trunc((*r)[i]) == (*r)[i] && std::abs((*r)[i]) < 9.0e18;
          if (integral) ints[i] = static_cast<std::int64_t>((*r)[i]);
        }
        if (integral) out = ints;
      }
      break;
    case Type::real_list:
      if (auto r = reals(v)) out = *r;
      break;
    case Type::string_list:
      if (std::holds_alternative<std::vector<std::string>>(v)) out = v;
      break;
  }
  if (!out) {
    throw std::logic_error("schema: default of '" + k.path + "' is not a " +
                           std::string(type_name(k.type)));
  }
  k.default_value = std::move(out);
  return *this;
}

const KeySpec* Schema::find_key(std::string_view schema_path) const {
  for (const KeySpec& k : keys_) {
    if (k.path == schema_path) return &k;
  }
  return nullptr;
}

const TableSpec* Schema::find_table(std::string_view schema_path) const {
  for (const TableSpec& t : tables_) {
    if (t.path == schema_path) return &t;
  }
  return nullptr;
}

TableSpec& Schema::ensure_table(std::string_view path) {
  for (TableSpec& t : tables_) {
    if (t.path == path) return t;
  }
  const auto segs = parse_path(path);
  if (!segs || segs->empty() || std::any_of(segs->begin(), segs->end(), [](const Segment& s) {
        return s.index.has_value();
      })) {
    throw std::logic_error("schema: malformed table path '" + std::string(path) + "'");
  }
  const std::string other = path.ends_with("[]") ? strip_marker(path) : std::string(path) + "[]";
  if (find_table(other) != nullptr || find_key(strip_marker(path)) != nullptr) {
    throw std::logic_error("schema: '" + std::string(path) +
                           "' is declared twice as different kinds");
  }
  ensure_table(parent_of(path));  // parents first, so tables_ lists parents before children
  tables_.push_back(TableSpec{std::string(path), "", false});
  return tables_.back();
}

Schema& Schema::table(std::string path, std::string doc, bool required) {
  TableSpec& t = ensure_table(path);
  t.doc = std::move(doc);
  t.required = required;
  return *this;
}

KeyBuilder Schema::key(std::string path, Type type, Dim dim) {
  const auto segs = parse_path(path);
  if (!segs || segs->empty() || segs->back().marker ||
      std::any_of(segs->begin(), segs->end(),
                  [](const Segment& s) { return s.index.has_value(); })) {
    throw std::logic_error("schema: malformed key path '" + path + "'");
  }
  if (find_key(path) != nullptr || find_table(path) != nullptr ||
      find_table(path + "[]") != nullptr) {
    throw std::logic_error("schema: key '" + path + "' is declared twice");
  }
  ensure_table(parent_of(path));
  KeySpec k;
  k.path = std::move(path);
  k.type = type;
  k.dim = dim;
  keys_.push_back(std::move(k));
  return KeyBuilder(*this, keys_.size() - 1);
}

std::string Schema::markdown() const {
  std::string out;
  const auto range_text = [](const KeySpec& k) -> std::string {
    if (!k.choices.empty()) {
      std::string s = "one of";
      for (std::size_t i = 0; i < k.choices.size(); ++i) {
        s += (i == 0 ? " `" : ", `") + quoted(k.choices[i]) + "`";
      }
      return s;
    }
    if (k.min && k.max) {
      return std::string(k.min_exclusive ? "(" : "[") + shortest(*k.min) + ", " + shortest(*k.max) +
             (k.max_exclusive ? ")" : "]");
    }
    if (k.min) return std::string(k.min_exclusive ? "> " : ">= ") + shortest(*k.min);
    if (k.max) return std::string(k.max_exclusive ? "< " : "<= ") + shortest(*k.max);
    return "";
  };
  std::vector<Dim> dims_used;
  for (const TableSpec& t : tables_) {
    std::vector<const KeySpec*> keys;
    for (const KeySpec& k : keys_) {
      if (parent_of(k.path) == t.path) keys.push_back(&k);
    }
    if (t.path.empty() && keys.empty()) continue;
    if (!out.empty()) out += "\n";
    out += t.path.empty() ? "## Top-level keys\n\n" : "## `" + toml_header(t) + "`\n\n";
    if (!t.doc.empty()) out += md_escape(t.doc) + "\n\n";
    if (t.is_array()) {
      out += std::string("Array of tables: repeat `") + toml_header(t) + "` once per element" +
             (t.required ? " (at least one is required)" : "") +
             ". In `--set`, address elements as `" + without_brackets(t.path) + "[0]`, `" +
             without_brackets(t.path) + "[1]`, ...\n\n";
    } else if (t.required) {
      out += "This table is required.\n\n";
    }
    if (keys.empty()) continue;
    out += "| Key | Type | Unit | Default | Range | Description |\n";
    out += "| --- | --- | --- | --- | --- | --- |\n";
    for (const KeySpec* k : keys) {
      if (k->dim != Dim::none &&
          std::find(dims_used.begin(), dims_used.end(), k->dim) == dims_used.end()) {
        dims_used.push_back(k->dim);
      }
      const std::string def = k->required ? "**required**"
                              : k->default_value
                                  ? "`" + format_value(*k->default_value, false) + "`"
                                  : "unset";
      out += "| `" + k->path + "` | " + md_escape(type_name(k->type)) + " | " +
             std::string(si_unit(k->dim)) + " | " + md_escape(def) + " | " +
             md_escape(range_text(*k)) + " | " + md_escape(k->doc) + " |\n";
    }
  }
  if (!dims_used.empty()) {
    std::sort(dims_used.begin(), dims_used.end());
    out += "\n## Units\n\n";
    out +=
        "Values are SI. A quantity may also be written as a string with a unit, e.g. "
        "`\"31 um\"`; the space is optional and `u`, `µ` and `μ` all mean micro.\n\n";
    out += "| Quantity | SI unit | Accepted units |\n| --- | --- | --- |\n";
    for (Dim d : dims_used) {
      out += "| " + std::string(dim_name(d)) + " | " + std::string(si_unit(d)) + " | " +
             accepted_units(d) + " |\n";
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Loading

// Walks a parsed TOML tree (with --set overrides already merged in) against the schema and fills
// a Config. Every problem is a ConfigError naming where the value came from.
class ConfigLoader {
 public:
  explicit ConfigLoader(Config& cfg) : cfg_(cfg), schema_(cfg.schema_) {}

  void load(toml::table& root, const std::vector<std::string>& overrides) {
    for (const KeySpec& k : schema_.keys()) check_default(k);
    for (const std::string& o : overrides) apply_override(root, o);
    walk_table(root, "", "");
    check_required();
  }

 private:
  // Where the value at a concrete path came from: the file, or the --set that replaced it.
  const std::string& origin(const std::string& concrete) const {
    const auto it = override_origin_.find(concrete);
    return it == override_origin_.end() ? cfg_.source_ : it->second;
  }

  [[noreturn]] void fail(const std::string& where, const std::string& msg) const {
    throw ConfigError(where + ": " + msg);
  }

  std::string suggestion(const std::string& schema_path, const std::string& concrete) const {
    // A plain key written where the schema has an array of tables, or the reverse, is a likely
    // mistake in --set: compare with the brackets removed first.
    std::vector<std::string> candidates;
    for (const KeySpec& k : schema_.keys()) candidates.push_back(k.path);
    for (const TableSpec& t : schema_.tables()) {
      if (!t.path.empty()) candidates.push_back(t.path);
    }
    for (const std::string& c : candidates) {
      if (without_brackets(c) == without_brackets(schema_path)) {
        return " (did you mean '" + instantiate(c, concrete) + "'?)";
      }
    }
    const std::string* best = nullptr;
    std::size_t best_d = std::numeric_limits<std::size_t>::max();
    for (const std::string& c : candidates) {
      const std::size_t d = edit_distance(schema_path, c);
      if (d < best_d) best_d = d, best = &c;
    }
    const std::size_t limit =
        std::max<std::size_t>(1, std::max(schema_path.size(), best ? best->size() : 0) / 4);
    if (best != nullptr && best_d <= limit) {
      return " (did you mean '" + instantiate(*best, concrete) + "'?)";
    }
    // The same name in another table: typically a top-level key written below a [table] header,
    // which TOML then puts inside that table.
    for (const std::string& c : candidates) {
      if (leaf_of(c) != leaf_of(schema_path)) continue;
      if (parent_of(c).empty()) {
        return " (did you mean '" + c + "'? top-level keys must come before the first [table])";
      }
      return " (did you mean '" + instantiate(c, concrete) + "'?)";
    }
    return "";
  }

  [[noreturn]] void unknown(const std::string& where, const std::string& schema_path,
                            const std::string& concrete, bool is_table) const {
    fail(where, std::string(is_table ? "unknown table '" : "unknown key '") + concrete + "'" +
                    suggestion(schema_path, concrete));
  }

  void apply_override(toml::table& root, const std::string& text) {
    const std::string where = "--set " + text;
    const std::size_t eq = text.find('=');
    const auto trim = [](std::string_view s) {
      while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
      while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
      return std::string(s);
    };
    const std::string key = trim(std::string_view(text).substr(0, eq));
    if (eq == std::string::npos || key.empty()) fail(where, "expected key=value");
    const std::string raw = trim(std::string_view(text).substr(eq + 1));
    const auto segs = parse_path(key);
    if (!segs || segs->empty()) fail(where, "malformed key '" + key + "'");
    for (const Segment& s : *segs) {
      if (s.marker) {
        fail(where, "'" + key + "' needs an element index, e.g. '" + s.name + "[0]'");
      }
    }
    const std::string spath = schema_path_of(*segs);
    const std::string concrete = concrete_path_of(*segs);
    const KeySpec* spec = schema_.find_key(spath);
    if (spec == nullptr) {
      if (schema_.find_table(spath) != nullptr || schema_.find_table(spath + "[]") != nullptr) {
        fail(where, "'" + key + "' is a table; set its keys one at a time");
      }
      unknown(where, spath, concrete, false);
    }

    // The value is TOML if it parses as one; otherwise (auto, 31um, lattice) a plain string.
    toml::table parsed;
    bool is_toml = false;
    try {
      const std::string doc = "v = " + raw;
      parsed = toml::parse(std::string_view(doc), std::string_view("--set"));
      is_toml = parsed.size() == 1 && parsed.contains("v");
    } catch (const toml::parse_error&) {
      is_toml = false;
    }
    // A string key takes the text as typed, so "--set output.name=2024" is not an integer error.
    if (is_toml && spec->type == Type::string && !parsed["v"].is_string()) is_toml = false;

    // Merge into the tree, creating missing plain tables; array elements must already exist.
    toml::table* table = &root;
    std::string at;
    for (std::size_t i = 0; i + 1 < segs->size(); ++i) {
      const Segment& s = (*segs)[i];
      at = join(at, s.name);
      toml::node* child = table->get(s.name);
      if (s.index) {
        toml::array* arr = child ? child->as_array() : nullptr;
        const std::size_t n = arr ? arr->size() : 0;
        if (*s.index >= n) {
          fail(where, "there is no element " + at + "[" + std::to_string(*s.index) +
                          "]: " + cfg_.source_ + " has " + std::to_string(n) + " [[" +
                          without_brackets(at) + "]] table" + (n == 1 ? "" : "s"));
        }
        table = arr->get(*s.index)->as_table();
        at += "[" + std::to_string(*s.index) + "]";
        if (table == nullptr) fail(where, "'" + at + "' in " + cfg_.source_ + " is not a table");
      } else if (child == nullptr) {
        table = table->insert(s.name, toml::table{}).first->second.as_table();
      } else if (child->is_table()) {
        table = child->as_table();
      } else {
        fail(where, "'" + at + "' in " + cfg_.source_ + " is not a table");
      }
    }
    if (is_toml) {
      table->insert_or_assign(segs->back().name, *parsed.get("v"));
    } else {
      table->insert_or_assign(segs->back().name, raw);
    }
    override_origin_[concrete] = where;
  }

  void walk_table(const toml::table& t, const std::string& concrete, const std::string& spath) {
    cfg_.tables_.insert(concrete);
    for (const auto& [k, node] : t) {
      const std::string name(k.str());
      const std::string cpath = join(concrete, name);
      const std::string where = origin(cpath);
      // Quoted keys with dots or brackets would alias schema paths; no schema key looks like that.
      if (!is_bare_key(name)) unknown(where, join(spath, name), cpath, node.is_table());
      const std::string child = join(spath, name);
      if (const KeySpec* ks = schema_.find_key(child)) {
        cfg_.values_[cpath] = convert(node, *ks, cpath, where);
        continue;
      }
      if (schema_.find_table(child) != nullptr) {
        const toml::table* sub = node.as_table();
        if (sub == nullptr) {
          fail(where, "key '" + cpath + "' = " + describe(node) + ": expected a table [" +
                          without_brackets(cpath) + "]");
        }
        walk_table(*sub, cpath, child);
        continue;
      }
      if (schema_.find_table(child + "[]") != nullptr) {
        const toml::array* arr = node.as_array();
        if (arr == nullptr || !std::all_of(arr->begin(), arr->end(),
                                           [](const toml::node& e) { return e.is_table(); })) {
          fail(where,
               "'" + cpath + "' must be an array of tables [[" + without_brackets(cpath) + "]]");
        }
        cfg_.counts_[cpath] = arr->size();
        for (std::size_t i = 0; i < arr->size(); ++i) {
          walk_table(*arr->get(i)->as_table(), cpath + "[" + std::to_string(i) + "]", child + "[]");
        }
        continue;
      }
      const toml::array* arr = node.as_array();
      const bool table_like = node.is_table() || (arr && !arr->empty() && arr->get(0)->is_table());
      unknown(where, child, cpath, table_like);
    }
  }

  // Converts one node to the key's SI value, enforcing type, unit, range and choices.
  Value convert(const toml::node& n, const KeySpec& k, const std::string& cpath,
                const std::string& where) const {
    const std::string head = "key '" + cpath + "' = " + describe(n);
    const std::string type_error = head + ": " + expected_text(k);
    // `element` is "" for a scalar, else "element i" of an array.
    const auto real_of = [&](const toml::node& e, const std::string& element) -> double {
      const std::string at = element.empty() ? head : head + ": " + element;
      double v = 0;
      if (const auto* f = e.as_floating_point()) {
        v = f->get();
        if (!std::isfinite(v)) fail(where, at + ": must be a finite number");
      } else if (const auto* i = e.as_integer()) {
        v = static_cast<double>(i->get());
      } else if (const auto* s = e.as_string()) {
        try {
          v = parse_quantity(s->get(), k.dim);
        } catch (const UnitError& err) {
          fail(where, at + ": " + err.what());
        }
      } else {
        fail(where,
             at + ": " + (element.empty() ? expected_text(k) : "expected " + expected_real(k.dim)));
      }
      check_range(v, k, where, element.empty() ? head : head + ": " + element + " = " + describe(e),
                  e.is_string());
      return v;
    };
    const auto int_of = [&](const toml::node& e, const std::string& element) -> std::int64_t {
      const auto i = as_int(e);
      if (!i) {
        if (element.empty()) fail(where, type_error);
        fail(where, head + ": " + element + ": expected an integer");
      }
      check_range(static_cast<double>(*i), k, where,
                  element.empty() ? head : head + ": " + element + " = " + std::to_string(*i),
                  false);
      return *i;
    };
    const auto string_of = [&](const toml::node& e, const std::string& element) -> std::string {
      const auto* s = e.as_string();
      if (s == nullptr) {
        if (element.empty()) fail(where, type_error);
        fail(where, head + ": " + element + ": expected a string");
      }
      if (!is_choice(s->get(), k)) {
        fail(where, head + (element.empty() ? "" : ": " + element + " = " + describe(e)) +
                        ": must be one of " + choices_text(k.choices));
      }
      return s->get();
    };
    const toml::array* arr = n.as_array();
    const auto element = [](std::size_t i) { return "element " + std::to_string(i); };

    switch (k.type) {
      case Type::real:
        return real_of(n, "");
      case Type::real_or_auto:
        if (const auto* s = n.as_string(); s && s->get() == "auto") return Auto{};
        return real_of(n, "");
      case Type::integer:
        return int_of(n, "");
      case Type::boolean:
        if (const auto* b = n.as_boolean()) return b->get();
        fail(where, type_error);
      case Type::string:
        return string_of(n, "");
      case Type::vec3: {
        if (arr == nullptr || arr->size() != 3) fail(where, type_error);
        Real3 out{};
        for (std::size_t i = 0; i < 3; ++i) out[i] = real_of(*arr->get(i), element(i));
        return out;
      }
      case Type::int3: {
        if (arr == nullptr || arr->size() != 3) fail(where, type_error);
        Int3 out{};
        for (std::size_t i = 0; i < 3; ++i) out[i] = int_of(*arr->get(i), element(i));
        return out;
      }
      case Type::real_list: {
        if (arr == nullptr) fail(where, type_error);
        std::vector<double> out;
        for (std::size_t i = 0; i < arr->size(); ++i)
          out.push_back(real_of(*arr->get(i), element(i)));
        return out;
      }
      case Type::string_list: {
        if (arr == nullptr) fail(where, type_error);
        std::vector<std::string> out;
        for (std::size_t i = 0; i < arr->size(); ++i)
          out.push_back(string_of(*arr->get(i), element(i)));
        return out;
      }
    }
    fail(where, type_error);
  }

  // `head` describes the value as written; a string is followed by its SI value, since
  // "-15 um" out of range "must be > 0 m" is only clear with the conversion shown.
  void check_range(double v, const KeySpec& k, const std::string& where, const std::string& head,
                   bool was_string) const {
    const auto why = range_violation(v, k);
    if (!why) return;
    const std::string value =
        was_string ? " (" + shortest(v) + unit_suffix(k.dim) + ")" : unit_suffix(k.dim);
    fail(where, head + value + " is out of range: " + *why);
  }

  void check_required() const {
    for (const TableSpec& t : schema_.tables()) {
      if (t.path.empty() || !t.required) continue;
      const std::string leaf = strip_marker(leaf_of(t.path));
      for (const std::string& parent : cfg_.instances(parent_of(t.path))) {
        const std::string c = join(parent, leaf);
        if (t.is_array()) {
          const auto it = cfg_.counts_.find(c);
          if (it == cfg_.counts_.end() || it->second == 0) {
            fail(cfg_.source_, "required table '" + c + "' is missing (at least one [[" +
                                   without_brackets(c) + "]] is needed" +
                                   (t.doc.empty() ? "" : ": " + t.doc) + ")");
          }
        } else if (!cfg_.tables_.contains(c)) {
          fail(cfg_.source_, "required table [" + without_brackets(c) + "] is missing" +
                                 (t.doc.empty() ? "" : " (" + t.doc + ")"));
        }
      }
    }
    for (const KeySpec& k : schema_.keys()) {
      if (!k.required) continue;
      for (const std::string& parent : cfg_.instances(parent_of(k.path))) {
        const std::string c = join(parent, leaf_of(k.path));
        if (cfg_.values_.contains(c)) continue;
        std::string note = k.doc;
        if (k.dim != Dim::none)
          note += (note.empty() ? "in " : ", in ") + std::string(si_unit(k.dim));
        fail(cfg_.source_,
             "required key '" + c + "' is missing" + (note.empty() ? "" : " (" + note + ")"));
      }
    }
  }

  Config& cfg_;
  const Schema& schema_;
  std::map<std::string, std::string> override_origin_;  // concrete path -> "--set k=v"
};

Config Config::from_file(const std::string& path, const Schema& schema,
                         const std::vector<std::string>& overrides) {
  // C stdio rather than ifstream: it reports why opening or reading failed through errno.
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    throw ConfigError("cannot read config file '" + path + "': " + std::strerror(errno));
  }
  std::string text;
  char buf[65536];
  std::size_t got = 0;
  while ((got = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, got);
  const bool failed = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (failed) throw ConfigError("cannot read config file '" + path + "': " + std::strerror(err));
  return from_string(text, path, schema, overrides);
}

Config Config::from_string(std::string_view toml_text, std::string source_name,
                           const Schema& schema, const std::vector<std::string>& overrides) {
  toml::table root;
  try {
    root = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    throw ConfigError(source_name + ":" + std::to_string(e.source().begin.line) + ":" +
                      std::to_string(e.source().begin.column) +
                      ": TOML syntax error: " + std::string(e.description()));
  }
  Config cfg(schema, std::move(source_name));
  ConfigLoader(cfg).load(root, overrides);
  return cfg;
}

// ---------------------------------------------------------------------------------------------
// Access

std::vector<std::string> Config::instances(std::string_view table_schema_path) const {
  if (table_schema_path.empty()) return {""};
  const std::string leaf = leaf_of(table_schema_path);
  std::vector<std::string> out;
  for (const std::string& parent : instances(parent_of(table_schema_path))) {
    if (leaf.ends_with("[]")) {
      const std::string c = join(parent, strip_marker(leaf));
      const auto it = counts_.find(c);
      const std::size_t n = it == counts_.end() ? 0 : it->second;
      for (std::size_t i = 0; i < n; ++i) out.push_back(c + "[" + std::to_string(i) + "]");
    } else if (const std::string c = join(parent, leaf); tables_.contains(c)) {
      out.push_back(c);
    }
  }
  return out;
}

namespace {

// Parses a concrete path for the getters; misuse is a programming error.
std::vector<Segment> concrete_segments(std::string_view path) {
  auto segs = parse_path(path);
  if (!segs || std::any_of(segs->begin(), segs->end(), [](const Segment& s) { return s.marker; })) {
    throw std::logic_error("config: malformed path '" + std::string(path) + "'");
  }
  return *segs;
}

}  // namespace

const Value& Config::lookup(std::string_view path, std::initializer_list<Type> types,
                            const KeySpec** spec) const {
  const std::vector<Segment> segs = concrete_segments(path);
  const KeySpec* k = schema_.find_key(schema_path_of(segs));
  if (k == nullptr) throw std::logic_error("config: unknown key '" + std::string(path) + "'");
  if (std::find(types.begin(), types.end(), k->type) == types.end()) {
    throw std::logic_error("config: key '" + std::string(path) + "' is a " +
                           std::string(type_name(k->type)) + ", read with the wrong getter");
  }
  if (spec != nullptr) *spec = k;
  // Indices must exist; an array element that is absent has no defaults to fall back on.
  std::string at;
  for (const Segment& s : segs) {
    at = join(at, s.name);
    if (s.index) {
      if (*s.index >= count(at)) {
        throw std::logic_error("config: '" + std::string(path) + "': index past count('" + at +
                               "') = " + std::to_string(count(at)));
      }
      at += "[" + std::to_string(*s.index) + "]";
    }
  }
  if (const auto it = values_.find(at); it != values_.end()) return it->second;
  if (k->default_value) return *k->default_value;
  throw std::logic_error("config: key '" + std::string(path) +
                         "' was not given and has no default; check present() first");
}

double Config::real(std::string_view path) const {
  const Value& v = lookup(path, {Type::real, Type::real_or_auto});
  if (std::holds_alternative<Auto>(v)) {
    throw std::logic_error("config: key '" + std::string(path) + "' is \"auto\"; check is_auto()");
  }
  return std::get<double>(v);
}

bool Config::is_auto(std::string_view path) const {
  return std::holds_alternative<Auto>(lookup(path, {Type::real_or_auto}));
}

std::int64_t Config::integer(std::string_view path) const {
  return std::get<std::int64_t>(lookup(path, {Type::integer}));
}

bool Config::boolean(std::string_view path) const {
  return std::get<bool>(lookup(path, {Type::boolean}));
}

std::string Config::string(std::string_view path) const {
  return std::get<std::string>(lookup(path, {Type::string}));
}

Real3 Config::vec3(std::string_view path) const {
  return std::get<Real3>(lookup(path, {Type::vec3}));
}

Int3 Config::int3(std::string_view path) const {
  return std::get<Int3>(lookup(path, {Type::int3}));
}

std::vector<double> Config::real_list(std::string_view path) const {
  return std::get<std::vector<double>>(lookup(path, {Type::real_list}));
}

std::vector<std::string> Config::string_list(std::string_view path) const {
  return std::get<std::vector<std::string>>(lookup(path, {Type::string_list}));
}

bool Config::present(std::string_view path) const {
  const std::vector<Segment> segs = concrete_segments(path);
  if (schema_.find_key(schema_path_of(segs)) == nullptr) {
    throw std::logic_error("config: unknown key '" + std::string(path) + "'");
  }
  return values_.contains(concrete_path_of(segs));
}

bool Config::has_table(std::string_view path) const {
  const std::vector<Segment> segs = concrete_segments(path);
  const std::string spath = schema_path_of(segs);
  const std::string concrete = concrete_path_of(segs);
  // Root, a plain table, or one element of an array ("cylinder[1]" has schema path "cylinder[]").
  if (segs.empty() || schema_.find_table(spath) != nullptr) return tables_.contains(concrete);
  // The array itself ("cylinder").
  if (schema_.find_table(spath + "[]") != nullptr) return counts_.contains(concrete);
  throw std::logic_error("config: unknown table '" + std::string(path) + "'");
}

std::size_t Config::count(std::string_view array_path) const {
  const std::vector<Segment> segs = concrete_segments(array_path);
  if (segs.empty() || segs.back().index ||
      schema_.find_table(schema_path_of(segs) + "[]") == nullptr) {
    throw std::logic_error("config: '" + std::string(array_path) + "' is not an array of tables");
  }
  const auto it = counts_.find(concrete_path_of(segs));
  return it == counts_.end() ? 0 : it->second;
}

// ---------------------------------------------------------------------------------------------
// Resolved output

void Config::write_table(std::string& out, const TableSpec& table, const std::string& concrete,
                         bool absent) const {
  const std::string comment = absent ? "# " : "";
  for (const KeySpec& k : schema_.keys()) {
    if (parent_of(k.path) != table.path) continue;
    const std::string leaf = leaf_of(k.path);
    const auto it = values_.find(join(concrete, leaf));
    const Value* v = it != values_.end() ? &it->second
                     : k.default_value   ? &*k.default_value
                                         : nullptr;
    const std::string unit = k.dim == Dim::none ? "" : "  # " + std::string(si_unit(k.dim));
    if (v == nullptr) {
      out += "# " + leaf + " is not set" + unit + "\n";
    } else {
      out += comment + leaf + " = " + format_value(*v, true) + unit + "\n";
    }
  }
  for (const TableSpec& child : schema_.tables()) {
    if (child.path.empty() || parent_of(child.path) != table.path) continue;
    const std::string c = join(concrete, strip_marker(leaf_of(child.path)));
    const std::string header = toml_header(child);
    if (child.is_array()) {
      const auto it = counts_.find(c);
      const std::size_t n = absent || it == counts_.end() ? 0 : it->second;
      if (n == 0) out += "\n# " + header + ": none given\n";
      for (std::size_t i = 0; i < n; ++i) {
        out += "\n" + header + "\n";
        write_table(out, child, c + "[" + std::to_string(i) + "]", false);
      }
    } else {
      // An absent table is written commented out: its defaults are visible, but reading the
      // file back must not make has_table() true or demand its required keys.
      const bool child_absent = absent || !tables_.contains(c);
      out +=
          "\n" + (child_absent ? "# " + header + "  (not given: defaults apply)" : header) + "\n";
      write_table(out, child, c, child_absent);
    }
  }
}

std::string Config::resolved_toml(const std::vector<std::string>& header_comment_lines) const {
  std::string out;
  for (const std::string& text : header_comment_lines) {
    std::size_t pos = 0;
    while (true) {
      const std::size_t nl = text.find('\n', pos);
      const std::string line = text.substr(pos, nl == std::string::npos ? nl : nl - pos);
      out += line.empty() ? "#\n" : "# " + line + "\n";
      if (nl == std::string::npos) break;
      pos = nl + 1;
    }
  }
  std::string body;
  write_table(body, schema_.tables().front(), "", false);
  // Tables start with a blank line to separate them; at the very top that is just noise.
  body.erase(0, body.find_first_not_of('\n'));
  return out + (out.empty() ? "" : "\n") + body;
}

std::string required_path(const Config& c, std::string_view key, std::string_view when) {
  std::string path = c.string(key);
  const std::string& src = c.source_name();
  if (path.empty())
    throw ConfigError(src + ": key '" + std::string(key) + "' is required when " +
                      std::string(when));
  const auto slash = src.find_last_of('/');
  if (path[0] != '/' && slash != std::string::npos) path = src.substr(0, slash + 1) + path;
  return path;
}

}  // namespace flexdem::cfg
