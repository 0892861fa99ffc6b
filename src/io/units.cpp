#include "io/units.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <numbers>
#include <string>
#include <system_error>

namespace flexdem::cfg {
namespace {

struct UnitDef {
  std::string_view name;
  Dim dim;
  int pow10;            // decimal scale to SI, applied exactly by shifting the exponent
  double factor = 1.0;  // remaining non-decimal factor (only degrees need one)
};

// Order within a dimension is the order shown to users. Every name is unique across dimensions so
// that a unit of the wrong dimension can be recognised and reported as such.
constexpr double kDegree = std::numbers::pi / 180.0;
constexpr std::array kUnits{
    UnitDef{"m", Dim::length, 0},
    UnitDef{"cm", Dim::length, -2},
    UnitDef{"mm", Dim::length, -3},
    UnitDef{"um", Dim::length, -6},
    UnitDef{"µm", Dim::length, -6},
    UnitDef{"nm", Dim::length, -9},
    UnitDef{"s", Dim::time, 0},
    UnitDef{"ms", Dim::time, -3},
    UnitDef{"us", Dim::time, -6},
    UnitDef{"µs", Dim::time, -6},
    UnitDef{"ns", Dim::time, -9},
    UnitDef{"ps", Dim::time, -12},
    UnitDef{"m/s", Dim::velocity, 0},
    UnitDef{"cm/s", Dim::velocity, -2},
    UnitDef{"mm/s", Dim::velocity, -3},
    UnitDef{"um/s", Dim::velocity, -6},
    UnitDef{"µm/s", Dim::velocity, -6},
    UnitDef{"kg/m^3", Dim::density, 0},
    UnitDef{"g/cm^3", Dim::density, 3},
    UnitDef{"Pa", Dim::pressure, 0},
    UnitDef{"kPa", Dim::pressure, 3},
    UnitDef{"MPa", Dim::pressure, 6},
    UnitDef{"GPa", Dim::pressure, 9},
    UnitDef{"N/m^3", Dim::stiffness_per_area, 0},
    UnitDef{"N/mm^3", Dim::stiffness_per_area, 9},
    UnitDef{"N/um^3", Dim::stiffness_per_area, 18},
    UnitDef{"N/µm^3", Dim::stiffness_per_area, 18},
    UnitDef{"N", Dim::force, 0},
    UnitDef{"mN", Dim::force, -3},
    UnitDef{"uN", Dim::force, -6},
    UnitDef{"µN", Dim::force, -6},
    UnitDef{"nN", Dim::force, -9},
    UnitDef{"1/s", Dim::rate, 0},
    UnitDef{"Hz", Dim::rate, 0},
    UnitDef{"kHz", Dim::rate, 3},
    UnitDef{"MHz", Dim::rate, 6},
    UnitDef{"kg", Dim::mass, 0},
    UnitDef{"g", Dim::mass, -3},
    UnitDef{"mg", Dim::mass, -6},
    UnitDef{"ug", Dim::mass, -9},
    UnitDef{"µg", Dim::mass, -9},
    UnitDef{"ng", Dim::mass, -12},
    UnitDef{"J", Dim::energy, 0},
    UnitDef{"mJ", Dim::energy, -3},
    UnitDef{"uJ", Dim::energy, -6},
    UnitDef{"µJ", Dim::energy, -6},
    UnitDef{"nJ", Dim::energy, -9},
    UnitDef{"pJ", Dim::energy, -12},
    UnitDef{"rad", Dim::angle, 0},
    UnitDef{"deg", Dim::angle, 0, kDegree},
};

constexpr std::string_view kMicroSign = "\u00B5";  // what kUnits uses
constexpr std::string_view kGreekMu = "\u03BC";    // looks identical, so accept it too

const UnitDef* find_unit(std::string_view name) {
  for (const UnitDef& u : kUnits) {
    if (u.name == name) return &u;
  }
  return nullptr;
}

std::string normalise_micro(std::string_view unit) {
  std::string out(unit);
  for (std::size_t pos = out.find(kGreekMu); pos != std::string::npos;
       pos = out.find(kGreekMu, pos)) {
    out.replace(pos, kGreekMu.size(), kMicroSign);
  }
  return out;
}

// "a length", "an energy": used in messages such as "'31 s' is a time, expected a length".
std::string with_article(Dim d) {
  if (d == Dim::none) return "a dimensionless number";
  const std::string_view name = dim_name(d);
  const bool vowel = std::string_view("aeiou").find(name.front()) != std::string_view::npos;
  return std::string(vowel ? "an " : "a ") + std::string(name);
}

bool is_space(char c) {
  return std::isspace(static_cast<unsigned char>(c)) != 0;
}
bool is_digit(char c) {
  return c >= '0' && c <= '9';
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

[[noreturn]] void fail_not_a_number(std::string_view text, Dim d) {
  std::string t(text);
  for (char& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const std::string_view unsigned_t =
      !t.empty() && (t[0] == '+' || t[0] == '-') ? std::string_view(t).substr(1) : t;
  if (unsigned_t.starts_with("nan") || unsigned_t.starts_with("inf")) {
    throw UnitError("'" + std::string(text) + "' is not a finite number");
  }
  if (d == Dim::none) throw UnitError("'" + std::string(text) + "' is not a number");
  throw UnitError("'" + std::string(text) + "' is not " + with_article(d) +
                  ": expected a number, optionally followed by a unit (" + accepted_units(d) + ")");
}

}  // namespace

std::string_view si_unit(Dim d) {
  switch (d) {
    case Dim::none:
      return "";
    case Dim::length:
      return "m";
    case Dim::time:
      return "s";
    case Dim::velocity:
      return "m/s";
    case Dim::density:
      return "kg/m^3";
    case Dim::pressure:
      return "Pa";
    case Dim::stiffness_per_area:
      return "N/m^3";
    case Dim::force:
      return "N";
    case Dim::rate:
      return "1/s";
    case Dim::mass:
      return "kg";
    case Dim::energy:
      return "J";
    case Dim::angle:
      return "rad";
  }
  return "";
}

std::string_view dim_name(Dim d) {
  switch (d) {
    case Dim::none:
      return "dimensionless";
    case Dim::length:
      return "length";
    case Dim::time:
      return "time";
    case Dim::velocity:
      return "velocity";
    case Dim::density:
      return "density";
    case Dim::pressure:
      return "pressure";
    case Dim::stiffness_per_area:
      return "stiffness per area";
    case Dim::force:
      return "force";
    case Dim::rate:
      return "rate";
    case Dim::mass:
      return "mass";
    case Dim::energy:
      return "energy";
    case Dim::angle:
      return "angle";
  }
  return "dimensionless";
}

std::string accepted_units(Dim d) {
  std::string out;
  for (const UnitDef& u : kUnits) {
    if (u.dim != d) continue;
    if (!out.empty()) out += ", ";
    out += u.name;
  }
  return out;
}

double parse_quantity(std::string_view text, Dim d) {
  const std::string_view s = trim(text);

  // Scan the number by hand (rather than letting from_chars decide where it ends) so that the
  // decimal exponent can be shifted by the unit's power of ten before conversion, and so that
  // "nan"/"inf", hex floats and the like are never accepted.
  std::size_t i = 0;
  bool negative = false;
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) negative = s[i++] == '-';
  const std::size_t mantissa_begin = i;
  std::size_t digits = 0;
  while (i < s.size() && is_digit(s[i])) ++i, ++digits;
  if (i < s.size() && s[i] == '.') {
    ++i;
    while (i < s.size() && is_digit(s[i])) ++i, ++digits;
  }
  if (digits == 0) fail_not_a_number(s, d);
  const std::string_view mantissa = s.substr(mantissa_begin, i - mantissa_begin);

  long long exponent = 0;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    std::size_t j = i + 1;
    if (j < s.size() && (s[j] == '+' || s[j] == '-')) ++j;
    std::size_t k = j;
    while (k < s.size() && is_digit(s[k])) ++k;
    // Without digits the 'e' belongs to the unit (and will then be reported as unknown).
    if (k > j) {
      const char* first = s.data() + (s[i + 1] == '+' ? i + 2 : i + 1);
      const auto [end, ec] = std::from_chars(first, s.data() + k, exponent);
      if (ec != std::errc{} || end != s.data() + k) {
        throw UnitError("'" + std::string(s) + "' is out of the range of a double");
      }
      i = k;
    }
  }
  // Beyond this any non-zero mantissa over- or underflows anyway; clamping keeps the shift below
  // from overflowing the integer.
  exponent = std::clamp(exponent, -1'000'000LL, 1'000'000LL);

  const std::string_view unit_text = trim(s.substr(i));
  const UnitDef* unit = nullptr;
  if (!unit_text.empty()) {
    const std::string name = normalise_micro(unit_text);
    unit = find_unit(name);
    if (unit == nullptr) {
      if (d == Dim::none) {
        throw UnitError("unknown unit '" + std::string(unit_text) +
                        "' for a dimensionless number (give a bare number)");
      }
      throw UnitError("unknown unit '" + std::string(unit_text) + "' for " + with_article(d) +
                      " (use " + accepted_units(d) + ")");
    }
    if (unit->dim != d) {
      throw UnitError("'" + std::string(s) + "' is " + with_article(unit->dim) + ", expected " +
                      with_article(d));
    }
  }

  // Rebuild "<mantissa>e<exponent + shift>" so the unit's power of ten is exact: "31 um" becomes
  // the double nearest to 31e-6, bit-identical to writing 31e-6 in SI.
  const std::string number =
      std::string(mantissa) + "e" + std::to_string(exponent + (unit ? unit->pow10 : 0));
  double value = 0.0;
  const auto [end, ec] = std::from_chars(number.data(), number.data() + number.size(), value);
  if (ec != std::errc{} || end != number.data() + number.size()) {
    throw UnitError("'" + std::string(s) + "' is out of the range of a double");
  }
  if (unit != nullptr) value *= unit->factor;
  if (!std::isfinite(value)) {
    throw UnitError("'" + std::string(s) + "' is out of the range of a double");
  }
  return negative ? -value : value;
}

}  // namespace flexdem::cfg
