#pragma once
// Schema-driven TOML configuration. A Schema lists every accepted key with its type, physical
// dimension, default, range and documentation; Config loads a TOML file plus command-line
// overrides ("--set key=value") against it. All validation happens at load time, so a run either
// starts with a fully checked configuration or fails before doing any work, with a message that
// names the file, the key, the offending value and its unit. Values are SI inside the program;
// quantities may be written either as SI numbers or as strings with units ("31 um", see units.hpp).
//
// Paths are dotted: "bond.kn". A segment "name[]" in a schema path declares an array of tables
// ([[name]] in TOML), e.g. "cylinder[].radius"; concrete paths index it: "cylinder[1].radius".
//
//   Schema s;
//   s.table("bond", "Bonds between lattice neighbours.", /*required=*/true);
//   s.real("bond.kn", Dim::stiffness_per_area).required().gt(0).doc("normal bond stiffness");
//   s.real("contact.restitution").def(0.5).ge(0).le(1).doc("coefficient of restitution");
//   s.real_or_auto("run.dt", Dim::time).def("auto").gt(0).doc("time step");
//   s.string("particles.source").def("lattice").choices({"lattice", "file"});
//   s.real("cylinder[].radius", Dim::length).required().gt(0);
//   Config c = Config::from_file("demo.toml", s, {"bond.kn=5e14"});
//   double kn = c.real("bond.kn");
#include <array>
#include <cstdint>
#include <initializer_list>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "io/units.hpp"

namespace flexdem::cfg {

/// A user-facing configuration problem (bad file, bad value, bad --set). The message is complete
/// and meant to be printed as is. Misuse of the API by program code throws std::logic_error.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Type {
  real,          // number in SI, or string with a unit of the key's Dim
  integer,       // TOML integer (a float with an integral value is accepted too)
  boolean,       // true / false
  string,        // TOML string
  real_or_auto,  // like real, or the string "auto"
  vec3,          // array of 3 reals, each a number or a unit string
  int3,          // array of 3 integers
  real_list,     // array of reals, each a number or a unit string
  string_list    // array of strings
};

/// "real", "integer", "boolean", "string", "real or \"auto\"", "vec3", "int3", "list of reals",
/// "list of strings".
std::string_view type_name(Type t);

/// The value "auto" of a real_or_auto key.
struct Auto {
  bool operator==(const Auto&) const = default;
};
using Real3 = std::array<double, 3>;
using Int3 = std::array<std::int64_t, 3>;
/// A key's value (always SI). Which alternative is used follows from the key's Type.
using Value = std::variant<double, std::int64_t, bool, std::string, Real3, Int3,
                           std::vector<double>, std::vector<std::string>, Auto>;

struct KeySpec {
  std::string path;  // schema path, e.g. "bond.kn" or "cylinder[].radius"
  Type type = Type::real;
  Dim dim = Dim::none;
  std::optional<Value> default_value;  // SI; none means "unset unless given" (see present())
  bool required = false;               // required whenever the parent table is present
  // Range, applied to each element of vec3/int3/real_list keys too.
  std::optional<double> min, max;
  bool min_exclusive = false, max_exclusive = false;
  std::vector<std::string> choices;  // allowed values of string / string_list keys
  std::string doc;
};

struct TableSpec {
  std::string path;  // "lattice", "cylinder[]" (array of tables), "" is the root
  std::string doc;
  bool required = false;  // a required array of tables needs at least one element
  bool is_array() const { return path.ends_with("[]"); }
};

class Schema;

/// Fluent refinement of the key just added to a Schema. Misuse (a range on a string key, a default
/// of the wrong type, a default on a required key) throws std::logic_error immediately.
class KeyBuilder {
 public:
  KeyBuilder& required();
  KeyBuilder& gt(double bound);  // > bound
  KeyBuilder& ge(double bound);  // >= bound
  KeyBuilder& lt(double bound);  // < bound
  KeyBuilder& le(double bound);  // <= bound
  KeyBuilder& choices(std::vector<std::string> allowed);
  KeyBuilder& doc(std::string text);

  // Defaults are SI. For real and real_or_auto keys a string default is parsed with the key's
  // unit ("0.3 ns", "auto"), and integers are accepted for reals. The many overloads exist only
  // so that literals (1.16, 5, true, "lattice", {0, 0, -1}) pick the intended alternative.
  KeyBuilder& def(Value v);
  KeyBuilder& def(double v) { return def(Value(v)); }
  KeyBuilder& def(int v) { return def(Value(std::int64_t{v})); }
  KeyBuilder& def(std::int64_t v) { return def(Value(v)); }
  KeyBuilder& def(bool v) { return def(Value(v)); }
  KeyBuilder& def(const char* v) { return def(Value(std::string(v))); }
  KeyBuilder& def(std::string v) { return def(Value(std::move(v))); }
  KeyBuilder& def(std::initializer_list<double> v);            // vec3, int3, real_list
  KeyBuilder& def(std::initializer_list<std::string_view> v);  // string_list

 private:
  friend class Schema;
  KeyBuilder(Schema& schema, std::size_t index) : schema_(&schema), index_(index) {}
  KeySpec& spec();
  Schema* schema_;
  std::size_t index_;
};

class Schema {
 public:
  /// Declares (or documents) a table; "name[]" declares an array of tables. Tables are also
  /// created implicitly by the keys inside them; declare them to give them docs or make them
  /// required. Markdown sections follow declaration order.
  Schema& table(std::string path, std::string doc, bool required = false);

  KeyBuilder key(std::string path, Type type, Dim dim = Dim::none);
  KeyBuilder real(std::string path, Dim dim = Dim::none) { return key(path, Type::real, dim); }
  KeyBuilder real_or_auto(std::string path, Dim dim = Dim::none) {
    return key(path, Type::real_or_auto, dim);
  }
  KeyBuilder integer(std::string path) { return key(path, Type::integer); }
  KeyBuilder boolean(std::string path) { return key(path, Type::boolean); }
  KeyBuilder string(std::string path) { return key(path, Type::string); }
  KeyBuilder vec3(std::string path, Dim dim = Dim::none) { return key(path, Type::vec3, dim); }
  KeyBuilder int3(std::string path) { return key(path, Type::int3); }
  KeyBuilder real_list(std::string path, Dim dim = Dim::none) {
    return key(path, Type::real_list, dim);
  }
  KeyBuilder string_list(std::string path) { return key(path, Type::string_list); }

  const std::vector<KeySpec>& keys() const { return keys_; }
  const std::vector<TableSpec>& tables() const { return tables_; }  // [0] is the root
  const KeySpec* find_key(std::string_view schema_path) const;
  const TableSpec* find_table(std::string_view schema_path) const;

  /// Markdown reference: a "##" section per table (root keys first) with its doc and a table of
  /// key | type | unit | default | range | description, then the accepted unit spellings.
  std::string markdown() const;

 private:
  friend class KeyBuilder;
  TableSpec& ensure_table(std::string_view path);
  std::vector<KeySpec> keys_;
  std::vector<TableSpec> tables_{TableSpec{}};
};

class Config {
 public:
  /// Loads and validates a file. Overrides are "key=value" strings as given to --set; they take
  /// precedence over the file. The value is parsed as a TOML value when it is one (5e14, true,
  /// [0, 0, 1], "6 um") and is otherwise taken as a plain string (auto, 31um); for string keys the
  /// raw text is always a valid value. Throws ConfigError.
  static Config from_file(const std::string& path, const Schema& schema,
                          const std::vector<std::string>& overrides = {});
  /// As from_file; `source_name` is used in messages in place of the file name.
  static Config from_string(std::string_view toml_text, std::string source_name,
                            const Schema& schema, const std::vector<std::string>& overrides = {});

  // Getters take concrete paths ("bond.kn", "cylinder[1].radius") and return SI values: the value
  // given in the file or by --set, else the schema default (also when the table is absent). An
  // unknown path, a getter of the wrong type, an index past count() or a key with neither value
  // nor default is a programming error and throws std::logic_error.
  double real(std::string_view path) const;   // real keys, and real_or_auto keys that aren't auto
  bool is_auto(std::string_view path) const;  // real_or_auto keys only
  std::int64_t integer(std::string_view path) const;
  bool boolean(std::string_view path) const;
  std::string string(std::string_view path) const;
  Real3 vec3(std::string_view path) const;
  Int3 int3(std::string_view path) const;
  std::vector<double> real_list(std::string_view path) const;
  std::vector<std::string> string_list(std::string_view path) const;

  /// True if the key was given in the file or by --set (not just defaulted).
  bool present(std::string_view path) const;
  /// True if the table ("lattice", "cylinder[0]") or array of tables ("cylinder") was given.
  bool has_table(std::string_view path) const;
  /// Number of elements of an array of tables ("cylinder", "body[0].mesh"); 0 when absent.
  std::size_t count(std::string_view array_path) const;

  const std::string& source_name() const { return source_; }
  const Schema& schema() const { return schema_; }

  /// The fully resolved configuration as TOML: every key, given or defaulted, in SI with enough
  /// digits to round-trip and a "# unit" comment. Tables absent from the input are written as
  /// comments (so that reading the output back gives the same values and the same tables).
  /// `header_comment_lines` become "# ..." lines at the top.
  std::string resolved_toml(const std::vector<std::string>& header_comment_lines = {}) const;

 private:
  Config(Schema schema, std::string source)
      : schema_(std::move(schema)), source_(std::move(source)) {}
  const Value& lookup(std::string_view path, std::initializer_list<Type> types,
                      const KeySpec** spec = nullptr) const;
  std::vector<std::string> instances(std::string_view table_schema_path) const;
  void write_table(std::string& out, const TableSpec& table, const std::string& concrete,
                   bool absent) const;

  friend class ConfigLoader;  // the load-and-validate pass, in config.cpp
  Schema schema_;
  std::string source_;
  std::map<std::string, Value, std::less<>> values_;        // concrete path -> given value
  std::set<std::string, std::less<>> tables_;               // concrete paths of given tables
  std::map<std::string, std::size_t, std::less<>> counts_;  // concrete array path -> size
};

/// The file named by the string key `key`, a relative path taken relative to the config file's
/// folder. An empty value is an error naming the key and `when` (the setting that requires it).
std::string required_path(const Config& c, std::string_view key, std::string_view when);

}  // namespace flexdem::cfg
