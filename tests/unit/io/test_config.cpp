#include "io/config.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace flexdem::cfg {
namespace {

// A schema shaped like flexdem's own: plain tables, an optional table with defaults, an array of
// tables, and every Type.
Schema demo_schema() {
  Schema s;
  s.string("title").def("untitled").doc("run title");
  s.table("bond", "Bonds between lattice neighbours.", /*required=*/true);
  s.real("bond.kn", Dim::stiffness_per_area)
      .required()
      .gt(0)
      .doc("normal bond stiffness per unit area");
  s.real("bond.kn_kt_ratio").def(1.16).gt(0).doc("ratio kn/kt");
  s.table("lattice", "Particle lattice.");
  s.real("lattice.spacing", Dim::length).required().gt(0).doc("lattice spacing");
  s.real("lattice.radius", Dim::length).def("15 um").gt(0).doc("particle radius");
  s.int3("lattice.counts").def({4, 4, 4}).ge(1).doc("particles along x, y, z");
  s.real("contact.restitution").def(0.5).ge(0).le(1).doc("coefficient of restitution");
  s.real("contact.friction").def(0.3).ge(0).lt(10).doc("Coulomb friction");
  s.real("damping.viscous_rate", Dim::rate).def(0.0).ge(0).doc("viscous damping rate");
  s.real_or_auto("run.dt", Dim::time).def("auto").gt(0).doc("time step");
  s.integer("run.steps").def(1000).ge(1).doc("number of steps");
  s.boolean("run.verbose").def(false).doc("log every step");
  s.vec3("run.gravity", Dim::velocity).def({0, 0, 0}).doc("not really a velocity; a vec3 test");
  s.string("particles.source").def("lattice").choices({"lattice", "file"}).doc("where from");
  s.real_list("output.times", Dim::time).doc("output times");
  s.string_list("output.fields").def({"x", "v"}).choices({"x", "v", "f"}).doc("fields written");
  s.table("cylinder[]", "Rigid cylinders.");
  s.string("cylinder[].name").required().doc("cylinder name");
  s.real("cylinder[].radius", Dim::length).required().gt(0).doc("cylinder radius");
  s.vec3("cylinder[].velocity", Dim::velocity).def({0, 0, -0.01}).doc("imposed velocity");
  return s;
}

constexpr const char* kMinimal = R"(
[bond]
kn = 1e15
)";

Config load(std::string_view text, const std::vector<std::string>& overrides = {}) {
  return Config::from_string(text, "demo.toml", demo_schema(), overrides);
}

// The ConfigError message of a load that is expected to fail.
std::string load_error(std::string_view text, const std::vector<std::string>& overrides = {}) {
  try {
    load(text, overrides);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// ---- defaults and required keys

TEST(ConfigLoad, defaults_are_readable_when_their_table_is_absent) {
  const Config c = load(kMinimal);
  EXPECT_FALSE(c.has_table("damping"));
  EXPECT_EQ(c.real("damping.viscous_rate"), 0.0);
  EXPECT_EQ(c.real("contact.restitution"), 0.5);
  EXPECT_EQ(c.real("lattice.radius"), 15e-6);  // string default, parsed with its unit
  EXPECT_EQ(c.integer("run.steps"), 1000);
  EXPECT_FALSE(c.boolean("run.verbose"));
  EXPECT_EQ(c.string("particles.source"), "lattice");
  EXPECT_EQ(c.int3("lattice.counts"), (Int3{4, 4, 4}));
  EXPECT_EQ(c.string_list("output.fields"), (std::vector<std::string>{"x", "v"}));
  EXPECT_EQ(c.string("title"), "untitled");
  EXPECT_TRUE(c.is_auto("run.dt"));
  EXPECT_FALSE(c.present("contact.restitution"));
  EXPECT_TRUE(c.present("bond.kn"));
  EXPECT_EQ(c.count("cylinder"), 0u);
}

TEST(ConfigLoad, values_from_the_file_replace_defaults) {
  const Config c = load(R"(
title = "drop test"
[bond]
kn = 2e15
kn_kt_ratio = 2
[run]
steps = 50
verbose = true
gravity = [0, 0, -9.81]
[output]
times = [1e-6, "2 us"]
fields = ["f"]
)");
  EXPECT_EQ(c.string("title"), "drop test");
  EXPECT_EQ(c.real("bond.kn"), 2e15);
  EXPECT_EQ(c.real("bond.kn_kt_ratio"), 2.0);  // TOML integer accepted for a real
  EXPECT_EQ(c.integer("run.steps"), 50);
  EXPECT_TRUE(c.boolean("run.verbose"));
  EXPECT_EQ(c.vec3("run.gravity"), (Real3{0, 0, -9.81}));
  EXPECT_EQ(c.real_list("output.times"), (std::vector<double>{1e-6, 2e-6}));
  EXPECT_EQ(c.string_list("output.fields"), (std::vector<std::string>{"f"}));
  EXPECT_TRUE(c.present("run.steps"));
  EXPECT_TRUE(c.has_table("run"));
}

TEST(ConfigLoad, required_key_missing_names_key_doc_and_unit) {
  EXPECT_EQ(load_error("[bond]\nkn_kt_ratio = 1\n"),
            "demo.toml: required key 'bond.kn' is missing (normal bond stiffness per unit area, in "
            "N/m^3)");
}

TEST(ConfigLoad, required_table_missing_is_an_error) {
  EXPECT_EQ(load_error("title = 'x'\n"),
            "demo.toml: required table [bond] is missing (Bonds between lattice neighbours.)");
}

TEST(ConfigLoad, required_key_of_an_optional_table_is_required_only_when_the_table_is_present) {
  EXPECT_NO_THROW(load(kMinimal));
  EXPECT_EQ(load_error(std::string(kMinimal) + "[lattice]\nradius = 1e-5\n"),
            "demo.toml: required key 'lattice.spacing' is missing (lattice spacing, in m)");
}

TEST(ConfigLoad, optional_key_without_default_is_absent_until_given) {
  const Config c = load(kMinimal);
  EXPECT_FALSE(c.present("output.times"));
  EXPECT_THROW(c.real_list("output.times"), std::logic_error);
}

// ---- unknown keys

TEST(ConfigLoad, unknown_key_suggests_the_nearest_known_key) {
  EXPECT_EQ(load_error("[bond]\nkn = 1\nkn_ratio = 2\n"),
            "demo.toml: unknown key 'bond.kn_ratio' (did you mean 'bond.kn_kt_ratio'?)");
  EXPECT_EQ(load_error(std::string(kMinimal) + "[latice]\nspacing = 1\n"),
            "demo.toml: unknown table 'latice' (did you mean 'lattice'?)");
}

TEST(ConfigLoad, top_level_key_below_a_table_header_gets_a_hint) {
  EXPECT_EQ(load_error(std::string(kMinimal) + "title = \"x\"\n"),
            "demo.toml: unknown key 'bond.title' (did you mean 'title'? top-level keys must come "
            "before the first [table])");
}

TEST(ConfigLoad, unknown_key_far_from_every_key_has_no_suggestion) {
  EXPECT_EQ(load_error(std::string(kMinimal) + "[run]\nflux_capacitor = 1\n"),
            "demo.toml: unknown key 'run.flux_capacitor'");
}

// ---- values: ranges, types, units

TEST(ConfigLoad, exclusive_lower_bound_rejects_the_bound_itself) {
  EXPECT_EQ(load_error("[bond]\nkn = 0\n"),
            "demo.toml: key 'bond.kn' = 0 N/m^3 is out of range: must be > 0 N/m^3");
  EXPECT_EQ(load_error(std::string(kMinimal) + "[lattice]\nspacing = 1e-5\nradius = -1.5e-5\n"),
            "demo.toml: key 'lattice.radius' = -1.5e-05 m is out of range: must be > 0 m");
}

TEST(ConfigLoad, inclusive_bounds_accept_the_bound_and_reject_beyond) {
  EXPECT_EQ(
      load(std::string(kMinimal) + "[contact]\nrestitution = 1\n").real("contact.restitution"),
      1.0);
  EXPECT_EQ(
      load(std::string(kMinimal) + "[contact]\nrestitution = 0\n").real("contact.restitution"),
      0.0);
  EXPECT_EQ(load_error(std::string(kMinimal) + "[contact]\nrestitution = 1.2\n"),
            "demo.toml: key 'contact.restitution' = 1.2 is out of range: must be <= 1");
  EXPECT_EQ(load_error(std::string(kMinimal) + "[contact]\nrestitution = -0.1\n"),
            "demo.toml: key 'contact.restitution' = -0.1 is out of range: must be >= 0");
}

TEST(ConfigLoad, exclusive_upper_bound_rejects_the_bound_itself) {
  EXPECT_EQ(load_error(std::string(kMinimal) + "[contact]\nfriction = 10\n"),
            "demo.toml: key 'contact.friction' = 10 is out of range: must be < 10");
  EXPECT_NO_THROW(load(std::string(kMinimal) + "[contact]\nfriction = 9.99\n"));
}

TEST(ConfigLoad, range_error_of_a_unit_string_shows_the_si_value) {
  EXPECT_EQ(
      load_error(std::string(kMinimal) + "[lattice]\nspacing = \"-15 um\"\n"),
      "demo.toml: key 'lattice.spacing' = \"-15 um\" (-1.5e-05 m) is out of range: must be > 0 "
      "m");
}

TEST(ConfigLoad, unit_strings_are_converted_to_si) {
  const Config c = load(R"(
[bond]
kn = "1e15 N/m^3"
[lattice]
spacing = "31 um"
radius = "15.5 µm"
[run]
dt = "0.3 ns"
)");
  EXPECT_EQ(c.real("bond.kn"), 1e15);
  EXPECT_EQ(c.real("lattice.spacing"), 31e-6);
  EXPECT_EQ(c.real("lattice.radius"), 15.5e-6);
  EXPECT_FALSE(c.is_auto("run.dt"));
  EXPECT_EQ(c.real("run.dt"), 3e-10);
}

TEST(ConfigLoad, unit_errors_name_the_key_and_value) {
  EXPECT_EQ(load_error(std::string(kMinimal) + "[lattice]\nspacing = \"31 parsec\"\n"),
            "demo.toml: key 'lattice.spacing' = \"31 parsec\": unknown unit 'parsec' for a length "
            "(use m, cm, mm, um, \u00B5m, nm)");
  EXPECT_EQ(load_error(std::string(kMinimal) + "[lattice]\nspacing = \"31 s\"\n"),
            "demo.toml: key 'lattice.spacing' = \"31 s\": '31 s' is a time, expected a length");
}

TEST(ConfigLoad, wrong_types_are_reported_with_what_was_expected) {
  EXPECT_EQ(load_error(std::string(kMinimal) + "[run]\nsteps = \"ten\"\n"),
            "demo.toml: key 'run.steps' = \"ten\": expected an integer");
  EXPECT_EQ(load_error(std::string(kMinimal) + "[run]\nsteps = 1.5\n"),
            "demo.toml: key 'run.steps' = 1.5: expected an integer");
  EXPECT_EQ(load_error(std::string(kMinimal) + "[run]\nverbose = 1\n"),
            "demo.toml: key 'run.verbose' = 1: expected true or false");
  EXPECT_EQ(load_error("title = 3\n" + std::string(kMinimal)),
            "demo.toml: key 'title' = 3: expected a string");
  EXPECT_EQ(load_error("[bond]\nkn = true\n"),
            "demo.toml: key 'bond.kn' = true: expected a stiffness per area (a number in N/m^3 or "
            "a string with a unit: N/m^3, N/mm^3, N/um^3, N/\u00B5m^3)");
  EXPECT_EQ(load_error(std::string(kMinimal) + "[run]\ngravity = [0, 1]\n"),
            "demo.toml: key 'run.gravity' = [0, 1]: expected an array of 3 numbers (in m/s, or "
            "strings with units)");
  EXPECT_EQ(load_error(std::string(kMinimal) + "[lattice]\nspacing = 1\ncounts = [1, 2.5, 3]\n"),
            "demo.toml: key 'lattice.counts' = [1, 2.5, 3]: element 1: expected an integer");
  EXPECT_EQ(load_error(std::string(kMinimal) + "[output]\nfields = \"x\"\n"),
            "demo.toml: key 'output.fields' = \"x\": expected an array of strings");
  EXPECT_EQ(load_error("bond = 5\n"), "demo.toml: key 'bond' = 5: expected a table [bond]");
}

TEST(ConfigLoad, integral_float_is_accepted_for_an_integer) {
  EXPECT_EQ(load(std::string(kMinimal) + "[run]\nsteps = 2e6\n").integer("run.steps"), 2000000);
}

TEST(ConfigLoad, nan_and_infinity_are_rejected) {
  EXPECT_EQ(load_error("[bond]\nkn = nan\n"),
            "demo.toml: key 'bond.kn' = nan: must be a finite number");
  EXPECT_EQ(load_error("[bond]\nkn = inf\n"),
            "demo.toml: key 'bond.kn' = inf: must be a finite number");
}

TEST(ConfigLoad, elements_of_vectors_and_lists_are_range_checked) {
  EXPECT_EQ(load_error(std::string(kMinimal) + "[lattice]\nspacing = 1\ncounts = [4, 0, 4]\n"),
            "demo.toml: key 'lattice.counts' = [4, 0, 4]: element 1 = 0 is out of range: must be "
            ">= 1");
  EXPECT_EQ(load_error(std::string(kMinimal) + "[output]\ntimes = [1, \"2 parsec\"]\n"),
            "demo.toml: key 'output.times' = [1, \"2 parsec\"]: element 1: unknown unit 'parsec' "
            "for a time (use s, ms, us, \u00B5s, ns, ps)");
}

TEST(ConfigLoad, choices_are_enforced_for_strings_and_string_lists) {
  EXPECT_EQ(load_error(std::string(kMinimal) + "[particles]\nsource = \"grid\"\n"),
            "demo.toml: key 'particles.source' = \"grid\": must be one of \"lattice\", \"file\"");
  EXPECT_EQ(load_error(std::string(kMinimal) + "[output]\nfields = [\"x\", \"q\"]\n"),
            "demo.toml: key 'output.fields' = [\"x\", \"q\"]: element 1 = \"q\": must be one of "
            "\"x\", \"v\", \"f\"");
  EXPECT_EQ(
      load(std::string(kMinimal) + "[particles]\nsource = \"file\"\n").string("particles.source"),
      "file");
}

TEST(ConfigLoad, real_or_auto_takes_auto_or_a_quantity) {
  EXPECT_TRUE(load(std::string(kMinimal) + "[run]\ndt = \"auto\"\n").is_auto("run.dt"));
  const Config c = load(std::string(kMinimal) + "[run]\ndt = 2e-10\n");
  EXPECT_FALSE(c.is_auto("run.dt"));
  EXPECT_EQ(c.real("run.dt"), 2e-10);
  EXPECT_THROW(load(kMinimal).real("run.dt"), std::logic_error);  // auto: check is_auto first
  EXPECT_EQ(load_error(std::string(kMinimal) + "[run]\ndt = \"automatic\"\n"),
            "demo.toml: key 'run.dt' = \"automatic\": 'automatic' is not a time: expected a "
            "number, optionally followed by a unit (s, ms, us, \u00B5s, ns, ps)");
  EXPECT_EQ(load_error(std::string(kMinimal) + "[run]\ndt = -1\n"),
            "demo.toml: key 'run.dt' = -1 s is out of range: must be > 0 s");
}

// ---- arrays of tables

constexpr const char* kCylinders = R"(
[bond]
kn = 1e15

[[cylinder]]
name = "left"
radius = "100 um"
velocity = [0, 0, "-10 mm/s"]

[[cylinder]]
name = "right"
radius = 2e-4
)";

TEST(ConfigArrays, count_and_element_access) {
  const Config c = load(kCylinders);
  EXPECT_TRUE(c.has_table("cylinder"));
  EXPECT_TRUE(c.has_table("cylinder[1]"));
  EXPECT_FALSE(c.has_table("cylinder[2]"));
  ASSERT_EQ(c.count("cylinder"), 2u);
  EXPECT_EQ(c.string("cylinder[0].name"), "left");
  EXPECT_EQ(c.real("cylinder[0].radius"), 100e-6);
  EXPECT_EQ(c.vec3("cylinder[0].velocity"), (Real3{0, 0, -10e-3}));
  EXPECT_EQ(c.string("cylinder[1].name"), "right");
  EXPECT_EQ(c.vec3("cylinder[1].velocity"), (Real3{0, 0, -0.01}));  // default per element
  EXPECT_FALSE(c.present("cylinder[1].velocity"));
  EXPECT_THROW(c.real("cylinder[2].radius"), std::logic_error);
  EXPECT_THROW(c.real("cylinder.radius"), std::logic_error);
}

TEST(ConfigArrays, each_element_is_validated) {
  EXPECT_EQ(load_error(std::string(kCylinders) + "[[cylinder]]\nname = \"c\"\n"),
            "demo.toml: required key 'cylinder[2].radius' is missing (cylinder radius, in m)");
  EXPECT_EQ(load_error(std::string(kCylinders) + "[[cylinder]]\nname = \"c\"\nradius = 0\n"),
            "demo.toml: key 'cylinder[2].radius' = 0 m is out of range: must be > 0 m");
  EXPECT_EQ(load_error(std::string(kCylinders) + "[[cylinder]]\nname = \"c\"\nradus = 1\n"),
            "demo.toml: unknown key 'cylinder[2].radus' (did you mean 'cylinder[2].radius'?)");
}

TEST(ConfigArrays, a_single_table_where_an_array_is_expected_is_an_error) {
  EXPECT_EQ(load_error(std::string(kMinimal) + "[cylinder]\nname = \"a\"\nradius = 1\n"),
            "demo.toml: 'cylinder' must be an array of tables [[cylinder]]");
}

TEST(ConfigArrays, inline_array_of_tables_is_accepted) {
  const Config c = load("cylinder = [{name = \"a\", radius = 1}, {name = \"b\", radius = 2}]\n" +
                        std::string(kMinimal));
  EXPECT_EQ(c.count("cylinder"), 2u);
  EXPECT_EQ(c.real("cylinder[1].radius"), 2.0);
}

// ---- overrides

TEST(ConfigOverride, plain_values_replace_file_values) {
  const Config c = load(kMinimal, {"bond.kn=5e14", "run.steps = 20", "run.verbose=true"});
  EXPECT_EQ(c.real("bond.kn"), 5e14);
  EXPECT_EQ(c.integer("run.steps"), 20);
  EXPECT_TRUE(c.boolean("run.verbose"));
  EXPECT_TRUE(c.present("run.steps"));
}

TEST(ConfigOverride, toml_typed_values_are_parsed) {
  const Config c = load(kMinimal, {"run.gravity=[0,0,1]", "title='abc'", "lattice.spacing=\"6 um\"",
                                   "output.fields=[\"f\", \"x\"]"});
  EXPECT_EQ(c.vec3("run.gravity"), (Real3{0, 0, 1}));
  EXPECT_EQ(c.string("title"), "abc");
  EXPECT_EQ(c.real("lattice.spacing"), 6e-6);
  EXPECT_EQ(c.string_list("output.fields"), (std::vector<std::string>{"f", "x"}));
}

TEST(ConfigOverride, non_toml_text_is_a_plain_string) {
  const Config c = load(kMinimal, {"run.dt=auto", "lattice.spacing=31um", "title=2024"});
  EXPECT_TRUE(c.is_auto("run.dt"));
  EXPECT_EQ(c.real("lattice.spacing"), 31e-6);
  EXPECT_TRUE(c.has_table("lattice"));   // setting a key creates its table
  EXPECT_EQ(c.string("title"), "2024");  // string keys take the text as typed
  EXPECT_FALSE(
      load(std::string(kMinimal) + "[run]\ndt = 1e-9\n", {"run.dt=auto"}).present("run.steps"));
  EXPECT_TRUE(
      load(std::string(kMinimal) + "[run]\ndt = 1e-9\n", {"run.dt=auto"}).is_auto("run.dt"));
}

TEST(ConfigOverride, array_element_can_be_addressed) {
  const Config c = load(kCylinders, {"cylinder[1].radius=300um", "cylinder[0].name=top"});
  EXPECT_EQ(c.real("cylinder[1].radius"), 300e-6);
  EXPECT_EQ(c.string("cylinder[0].name"), "top");
  EXPECT_EQ(c.real("cylinder[0].radius"), 100e-6);
}

TEST(ConfigOverride, missing_array_element_is_a_clear_error) {
  EXPECT_EQ(load_error(kCylinders, {"cylinder[2].radius=1"}),
            "--set cylinder[2].radius=1: there is no element cylinder[2]: demo.toml has 2 "
            "[[cylinder]] tables");
  EXPECT_EQ(load_error(kCylinders, {"cylinder[].radius=1"}),
            "--set cylinder[].radius=1: 'cylinder[].radius' needs an element index, e.g. "
            "'cylinder[0]'");
  EXPECT_EQ(load_error(kCylinders, {"cylinder.radius=1"}),
            "--set cylinder.radius=1: unknown key 'cylinder.radius' (did you mean "
            "'cylinder[0].radius'?)");
}

TEST(ConfigOverride, unknown_key_is_an_error) {
  EXPECT_EQ(load_error(kMinimal, {"bond.kx=1"}),
            "--set bond.kx=1: unknown key 'bond.kx' (did you mean 'bond.kn'?)");
  EXPECT_EQ(load_error(kMinimal, {"bond=1"}),
            "--set bond=1: 'bond' is a table; set its keys one at a time");
  EXPECT_EQ(load_error(kMinimal, {"bond.kn"}), "--set bond.kn: expected key=value");
}

TEST(ConfigOverride, bad_value_names_the_set_argument) {
  EXPECT_EQ(load_error(kMinimal, {"bond.kn=-1"}),
            "--set bond.kn=-1: key 'bond.kn' = -1 N/m^3 is out of range: must be > 0 N/m^3");
  EXPECT_EQ(load_error(kMinimal, {"run.steps=ten"}),
            "--set run.steps=ten: key 'run.steps' = \"ten\": expected an integer");
  EXPECT_EQ(load_error(kCylinders, {"cylinder[0].radius=-15um"}),
            "--set cylinder[0].radius=-15um: key 'cylinder[0].radius' = \"-15um\" (-1.5e-05 m) is "
            "out of range: must be > 0 m");
}

TEST(ConfigOverride, override_fixes_an_invalid_file_value) {
  // The file value is replaced before validation, so only the final value is checked.
  EXPECT_EQ(load("[bond]\nkn = -1\n", {"bond.kn=1"}).real("bond.kn"), 1.0);
}

TEST(ConfigOverride, later_override_wins) {
  EXPECT_EQ(load(kMinimal, {"run.steps=5", "run.steps=7"}).integer("run.steps"), 7);
}

// ---- resolved output

TEST(ConfigResolved, round_trip_gives_bit_identical_values) {
  const std::string text = std::string(kCylinders) + R"(
[lattice]
spacing = "31 um"
radius = 0.1
counts = [3, 5, 7]
[contact]
restitution = 0.3333333333333333
[run]
dt = "0.3 ns"
gravity = [1e-300, -0.0, 123456789.123456789]
[output]
times = [0.1, 0.2, 0.30000000000000004]
)";
  const Config a = load(text);
  const std::string resolved = a.resolved_toml({"resolved by test", "second line"});
  const Config b = Config::from_string(resolved, "resolved.toml", demo_schema());
  const Schema schema = demo_schema();
  for (const KeySpec& k : schema.keys()) {
    std::vector<std::string> paths;
    if (k.path.starts_with("cylinder[]")) {
      for (std::size_t i = 0; i < a.count("cylinder"); ++i) {
        paths.push_back("cylinder[" + std::to_string(i) + "]" + k.path.substr(10));
      }
    } else {
      paths.push_back(k.path);
    }
    for (const std::string& p : paths) {
      SCOPED_TRACE(p);
      switch (k.type) {
        case Type::real:
          EXPECT_TRUE(same_bits(a.real(p), b.real(p)));
          break;
        case Type::real_or_auto:
          ASSERT_EQ(a.is_auto(p), b.is_auto(p));
          if (!a.is_auto(p)) {
            EXPECT_TRUE(same_bits(a.real(p), b.real(p)));
          }
          break;
        case Type::integer:
          EXPECT_EQ(a.integer(p), b.integer(p));
          break;
        case Type::boolean:
          EXPECT_EQ(a.boolean(p), b.boolean(p));
          break;
        case Type::string:
          EXPECT_EQ(a.string(p), b.string(p));
          break;
        case Type::vec3:
          for (std::size_t i = 0; i < 3; ++i) {
            EXPECT_TRUE(same_bits(a.vec3(p)[i], b.vec3(p)[i]));
          }
          break;
        case Type::int3:
          EXPECT_EQ(a.int3(p), b.int3(p));
          break;
        case Type::real_list: {
          const auto x = a.real_list(p), y = b.real_list(p);
          ASSERT_EQ(x.size(), y.size());
          for (std::size_t i = 0; i < x.size(); ++i) EXPECT_TRUE(same_bits(x[i], y[i]));
          break;
        }
        case Type::string_list:
          EXPECT_EQ(a.string_list(p), b.string_list(p));
          break;
      }
    }
  }
  EXPECT_EQ(b.count("cylinder"), 2u);
  EXPECT_TRUE(std::signbit(b.vec3("run.gravity")[1]));
  // Absent tables stay absent: their defaults are written as comments only.
  EXPECT_FALSE(b.has_table("damping"));
  EXPECT_TRUE(b.has_table("lattice"));
}

TEST(ConfigResolved, writes_header_si_values_and_unit_comments) {
  const std::string out = load(kCylinders, {"bond.kn=1e15"}).resolved_toml({"generated", ""});
  EXPECT_EQ(out.rfind("# generated\n#\n\n", 0), 0u) << out;
  EXPECT_NE(out.find("kn = 1e+15  # N/m^3\n"), std::string::npos) << out;
  EXPECT_NE(out.find("kn_kt_ratio = 1.16\n"), std::string::npos) << out;
  EXPECT_NE(out.find("[[cylinder]]\nname = \"left\"\nradius = 1e-04  # m\n"), std::string::npos)
      << out;
  EXPECT_NE(out.find("velocity = [0.0, 0.0, -0.01]  # m/s\n"), std::string::npos) << out;
  EXPECT_NE(out.find("# viscous_rate = 0.0  # 1/s\n"), std::string::npos) << out;
  EXPECT_NE(out.find("# [damping]"), std::string::npos) << out;
  EXPECT_NE(out.find("title = \"untitled\"\n"), std::string::npos) << out;
}

TEST(ConfigResolved, whole_numbers_stay_floats_for_real_keys) {
  const std::string out = load("[bond]\nkn = 3\n").resolved_toml({});
  EXPECT_NE(out.find("kn = 3.0  # N/m^3\n"), std::string::npos) << out;
}

// ---- markdown, syntax errors, files

TEST(ConfigMarkdown, lists_every_key_and_table) {
  const Schema s = demo_schema();
  const std::string md = s.markdown();
  for (const KeySpec& k : s.keys()) {
    EXPECT_NE(md.find("| `" + k.path + "` |"), std::string::npos) << k.path;
  }
  EXPECT_NE(md.find("## `[bond]`\n\nBonds between lattice neighbours.\n\nThis table is required."),
            std::string::npos);
  EXPECT_NE(md.find("## `[[cylinder]]`"), std::string::npos);
  EXPECT_NE(md.find("| `bond.kn` | real | N/m^3 | **required** | > 0 | normal bond stiffness per "
                    "unit area |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| `contact.restitution` | real |  | `0.5` | [0, 1] |"), std::string::npos);
  EXPECT_NE(md.find("| `contact.friction` | real |  | `0.3` | [0, 10) |"), std::string::npos);
  EXPECT_NE(md.find("one of `\"lattice\"`, `\"file\"`"), std::string::npos);
  EXPECT_NE(md.find("| length | m | m, cm, mm, um, \u00B5m, nm |"), std::string::npos);
}

TEST(ConfigLoad, syntax_error_names_line_and_column) {
  const std::string msg = load_error("[bond]\nkn = 1e15\nspacing = = 3\n");
  EXPECT_EQ(msg.rfind("demo.toml:3:", 0), 0u) << msg;
  EXPECT_NE(msg.find("TOML syntax error"), std::string::npos) << msg;
}

TEST(ConfigLoad, missing_file_reports_the_os_error) {
  try {
    Config::from_file("/nonexistent/x.toml", demo_schema());
    FAIL() << "no exception";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "cannot read config file '/nonexistent/x.toml': No such file or directory");
  }
}

TEST(ConfigLoad, errors_are_deterministic) {
  const std::string bad = "[bond]\nkn = -1\n[run]\nsteps = 0\nbogus = 1\n";
  EXPECT_EQ(load_error(bad), load_error(bad));
}

// ---- programming errors

TEST(ConfigApi, wrong_getter_or_unknown_path_is_a_logic_error) {
  const Config c = load(kMinimal);
  EXPECT_THROW(c.real("bond.nope"), std::logic_error);
  EXPECT_THROW(c.integer("bond.kn"), std::logic_error);
  EXPECT_THROW(c.is_auto("bond.kn"), std::logic_error);
  EXPECT_THROW(c.count("bond"), std::logic_error);
  EXPECT_THROW(c.has_table("nosuchtable"), std::logic_error);
  EXPECT_THROW(c.present("bond..kn"), std::logic_error);
}

TEST(ConfigApi, schema_misuse_is_a_logic_error) {
  Schema s;
  s.real("a.x");
  EXPECT_THROW(s.real("a.x"), std::logic_error);          // duplicate
  EXPECT_THROW(s.string("a.y").gt(0), std::logic_error);  // range on a string
  EXPECT_THROW(s.real("a.z").choices({"q"}), std::logic_error);
  EXPECT_THROW(s.integer("a.w").def("five"), std::logic_error);
  EXPECT_THROW(s.real("a.v", Dim::length).def("3 s"), std::logic_error);
  EXPECT_THROW(s.real("a.u").def(1.0).required(), std::logic_error);
  EXPECT_THROW(s.table("a[]", ""), std::logic_error);  // 'a' is already a plain table
  Schema bad_default;
  bad_default.real("r").def(-1.0).gt(0);
  EXPECT_THROW(Config::from_string("", "x", bad_default), std::logic_error);
}

}  // namespace
}  // namespace flexdem::cfg
