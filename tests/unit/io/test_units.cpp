#include "io/units.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace flexdem::cfg {
namespace {

std::string unit_error(std::string_view text, Dim d) {
  try {
    parse_quantity(text, d);
  } catch (const UnitError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Units, micrometre_with_micro_sign_and_ascii_u_agree) {
  const double expected = 31e-6;
  EXPECT_EQ(parse_quantity("31 um", Dim::length), expected);
  EXPECT_EQ(parse_quantity("31um", Dim::length), expected);
  EXPECT_EQ(parse_quantity("31 \u00B5m", Dim::length), expected);  // micro sign
  EXPECT_EQ(parse_quantity("31 \u03BCm", Dim::length), expected);  // Greek mu
  EXPECT_EQ(parse_quantity("2 \u00B5s", Dim::time), parse_quantity("2 us", Dim::time));
  EXPECT_EQ(parse_quantity("5 \u00B5N", Dim::force), parse_quantity("5 uN", Dim::force));
  EXPECT_EQ(parse_quantity("7 \u03BCm/s", Dim::velocity), 7e-6);
}

TEST(Units, prefixes_shift_the_decimal_exponent_exactly) {
  // Bit-identical to writing the SI value, which multiplying by 1e-3 would not always give.
  EXPECT_EQ(parse_quantity("4.27 mm", Dim::length), 4.27e-3);
  EXPECT_EQ(parse_quantity("0.3 ns", Dim::time), 3e-10);
  EXPECT_EQ(parse_quantity("1.1e2 mm", Dim::length), 1.1e-1);
  EXPECT_EQ(parse_quantity("169 GPa", Dim::pressure), 169e9);
  EXPECT_EQ(parse_quantity("0.7 um", Dim::length), 0.7e-6);
}

TEST(Units, every_dimension_parses_its_units_into_si) {
  const std::vector<std::tuple<const char*, Dim, double>> cases = {
      {"1 m", Dim::length, 1.0},
      {"2.5 cm", Dim::length, 2.5e-2},
      {"3 nm", Dim::length, 3e-9},
      {"3e-10 s", Dim::time, 3e-10},
      {"0.5 ms", Dim::time, 0.5e-3},
      {"4 ps", Dim::time, 4e-12},
      {"10 mm/s", Dim::velocity, 10e-3},
      {"-3 m/s", Dim::velocity, -3.0},
      {"5 cm/s", Dim::velocity, 5e-2},
      {"20 um/s", Dim::velocity, 20e-6},
      {"3980 kg/m^3", Dim::density, 3980.0},
      {"3.98 g/cm^3", Dim::density, 3.98e3},
      {"1 Pa", Dim::pressure, 1.0},
      {"2 kPa", Dim::pressure, 2e3},
      {"3 MPa", Dim::pressure, 3e6},
      {"1e15 N/m^3", Dim::stiffness_per_area, 1e15},
      {"2 N/mm^3", Dim::stiffness_per_area, 2e9},
      {"0.001 N/um^3", Dim::stiffness_per_area, 0.001e18},
      {"1 N", Dim::force, 1.0},
      {"5 mN", Dim::force, 5e-3},
      {"5 uN", Dim::force, 5e-6},
      {"5 nN", Dim::force, 5e-9},
      {"100 1/s", Dim::rate, 100.0},
      {"50 Hz", Dim::rate, 50.0},
      {"2 kHz", Dim::rate, 2e3},
      {"1 MHz", Dim::rate, 1e6},
      {"1 kg", Dim::mass, 1.0},
      {"3 g", Dim::mass, 3e-3},
      {"7 mg", Dim::mass, 7e-6},
      {"7 ng", Dim::mass, 7e-12},
      {"2 J", Dim::energy, 2.0},
      {"3 pJ", Dim::energy, 3e-12},
      {"0.25 rad", Dim::angle, 0.25},
  };
  for (const auto& [text, dim, expected] : cases) {
    EXPECT_EQ(parse_quantity(text, dim), expected) << text;
  }
  EXPECT_DOUBLE_EQ(parse_quantity("180 deg", Dim::angle), std::numbers::pi);
  EXPECT_DOUBLE_EQ(parse_quantity("90deg", Dim::angle), std::numbers::pi / 2);
}

TEST(Units, every_listed_unit_is_accepted_for_its_dimension_and_si_unit_is_one) {
  for (Dim d :
       {Dim::length, Dim::time, Dim::velocity, Dim::density, Dim::pressure, Dim::stiffness_per_area,
        Dim::force, Dim::rate, Dim::mass, Dim::energy, Dim::angle}) {
    EXPECT_EQ(parse_quantity("1 " + std::string(si_unit(d)), d), 1.0) << dim_name(d);
    const std::string list = accepted_units(d);
    ASSERT_FALSE(list.empty());
    std::size_t pos = 0;
    while (pos < list.size()) {
      const std::size_t comma = std::min(list.find(", ", pos), list.size());
      const std::string unit = list.substr(pos, comma - pos);
      EXPECT_NO_THROW(parse_quantity("2 " + unit, d)) << unit;
      pos = comma + 2;
    }
  }
  EXPECT_EQ(accepted_units(Dim::none), "");
  EXPECT_EQ(accepted_units(Dim::length), "m, cm, mm, um, \u00B5m, nm");
}

TEST(Units, si_unit_and_dim_name_spellings) {
  EXPECT_EQ(si_unit(Dim::none), "");
  EXPECT_EQ(si_unit(Dim::density), "kg/m^3");
  EXPECT_EQ(si_unit(Dim::stiffness_per_area), "N/m^3");
  EXPECT_EQ(si_unit(Dim::rate), "1/s");
  EXPECT_EQ(si_unit(Dim::angle), "rad");
  EXPECT_EQ(dim_name(Dim::none), "dimensionless");
  EXPECT_EQ(dim_name(Dim::length), "length");
  EXPECT_EQ(dim_name(Dim::stiffness_per_area), "stiffness per area");
}

TEST(Units, bare_numbers_are_si_for_every_dimension) {
  EXPECT_EQ(parse_quantity("1e-6", Dim::length), 1e-6);
  EXPECT_EQ(parse_quantity("3e-10", Dim::time), 3e-10);
  EXPECT_EQ(parse_quantity("-2.5", Dim::none), -2.5);
  EXPECT_EQ(parse_quantity("+7", Dim::force), 7.0);
  EXPECT_EQ(parse_quantity("  .5  ", Dim::none), 0.5);
  EXPECT_EQ(parse_quantity("5.", Dim::none), 5.0);
  EXPECT_EQ(parse_quantity("1E3", Dim::none), 1000.0);
}

TEST(Units, dimensionless_accepts_only_bare_numbers) {
  EXPECT_EQ(unit_error("5 mm", Dim::none), "'5 mm' is a length, expected a dimensionless number");
  EXPECT_EQ(unit_error("5 foo", Dim::none),
            "unknown unit 'foo' for a dimensionless number (give a bare number)");
}

TEST(Units, unknown_unit_lists_the_accepted_ones) {
  EXPECT_EQ(unit_error("31 parsec", Dim::length),
            "unknown unit 'parsec' for a length (use m, cm, mm, um, \u00B5m, nm)");
  EXPECT_EQ(unit_error("1 erg", Dim::energy),
            "unknown unit 'erg' for an energy (use J, mJ, uJ, \u00B5J, nJ, pJ)");
  // Units are case-sensitive: "MM" is not millimetre.
  EXPECT_NE(unit_error("1 MM", Dim::length).find("unknown unit 'MM'"), std::string::npos);
}

TEST(Units, unit_of_another_dimension_is_named) {
  EXPECT_EQ(unit_error("31 s", Dim::length), "'31 s' is a time, expected a length");
  EXPECT_EQ(unit_error("1 GPa", Dim::stiffness_per_area),
            "'1 GPa' is a pressure, expected a stiffness per area");
  EXPECT_EQ(unit_error("10 mm", Dim::velocity), "'10 mm' is a length, expected a velocity");
  EXPECT_EQ(unit_error("3 deg", Dim::time), "'3 deg' is an angle, expected a time");
}

TEST(Units, garbage_and_trailing_text_are_rejected) {
  for (const char* text : {"", "   ", "abc", "um", "31 um extra", "1.2.3 m", "--1", "e5", "1e",
                           "0x10", "1,5 mm", "m 5"}) {
    EXPECT_THROW(parse_quantity(text, Dim::length), UnitError) << "'" << text << "'";
  }
  EXPECT_EQ(unit_error("abc", Dim::none), "'abc' is not a number");
  EXPECT_EQ(unit_error("abc", Dim::length),
            "'abc' is not a length: expected a number, optionally followed by a unit (m, cm, mm, "
            "um, \u00B5m, nm)");
  EXPECT_EQ(unit_error("31 um extra", Dim::length),
            "unknown unit 'um extra' for a length (use m, cm, mm, um, \u00B5m, nm)");
}

TEST(Units, nan_infinity_and_overflow_are_rejected) {
  EXPECT_EQ(unit_error("nan", Dim::none), "'nan' is not a finite number");
  EXPECT_EQ(unit_error("NaN m", Dim::length), "'NaN m' is not a finite number");
  EXPECT_EQ(unit_error("-inf", Dim::time), "'-inf' is not a finite number");
  EXPECT_EQ(unit_error("infinity", Dim::none), "'infinity' is not a finite number");
  EXPECT_THROW(parse_quantity("1e999", Dim::none), UnitError);
  // Finite as written, but the prefix pushes it past the largest double.
  EXPECT_THROW(parse_quantity("1e300 GPa", Dim::pressure), UnitError);
  EXPECT_THROW(parse_quantity("1e99999999999999999999 m", Dim::length), UnitError);
}

TEST(Units, unit_error_is_a_runtime_error) {
  try {
    parse_quantity("1 parsec", Dim::length);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("parsec"), std::string::npos);
  }
}

}  // namespace
}  // namespace flexdem::cfg
