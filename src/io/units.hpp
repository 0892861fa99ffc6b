#pragma once
// Physical quantities written with units in config files and on the command line ("31 um",
// "0.3 ns", "169 GPa"), converted to SI. Everything inside flexdem is SI; units exist only at this
// boundary so that input files can be written in the units an experimentalist thinks in.
//
// Accepted units per dimension (see also accepted_units()):
//   none                 bare number only
//   length               m, cm, mm, um, µm, nm
//   time                 s, ms, us, µs, ns, ps
//   velocity             m/s, cm/s, mm/s, um/s, µm/s
//   density              kg/m^3, g/cm^3
//   pressure             Pa, kPa, MPa, GPa
//   stiffness_per_area   N/m^3, N/mm^3, N/um^3, N/µm^3
//   force                N, mN, uN, µN, nN
//   rate                 1/s, Hz, kHz, MHz
//   mass                 kg, g, mg, ug, µg, ng
//   energy               J, mJ, uJ, µJ, nJ, pJ
//   angle                rad, deg
// The micro prefix may be written as 'u', as the micro sign U+00B5 or as the Greek mu U+03BC.
// A number without a unit is taken to be SI for every dimension. Space between number and unit is
// optional. Unit spellings are case-sensitive ("mm" vs "Mm" matters for prefixes).
#include <stdexcept>
#include <string>
#include <string_view>

namespace flexdem::cfg {

enum class Dim {
  none,
  length,
  time,
  velocity,
  density,
  pressure,
  stiffness_per_area,
  force,
  rate,
  mass,
  energy,
  angle
};

/// Thrown for text that is not a valid quantity of the requested dimension. The message is meant
/// to be shown to a user as is (the config layer prefixes it with the file and key).
class UnitError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// SI unit of the dimension: "" (none), "m", "s", "m/s", "kg/m^3", "Pa", "N/m^3", "N", "1/s", "kg",
/// "J", "rad".
std::string_view si_unit(Dim d);

/// Human-readable name: "dimensionless", "length", "time", "velocity", "density", "pressure",
/// "stiffness per area", "force", "rate", "mass", "energy", "angle".
std::string_view dim_name(Dim d);

/// Comma-separated list of the unit spellings accepted for `d`, e.g. "m, cm, mm, um, µm, nm";
/// empty for Dim::none. Used in error messages and generated docs.
std::string accepted_units(Dim d);

/// Parses "31 um", "31um", "31 µm", "0.3 ns", "1e15 N/m^3", "-10 mm/s" or a bare SI number
/// ("1e-6") into SI. Surrounding whitespace is ignored. Rejects NaN, infinities, values that
/// overflow, unknown units, units of another dimension and trailing garbage with a UnitError.
/// Pure powers of ten are applied by shifting the decimal exponent, so "31 um" gives exactly the
/// same double as "31e-6".
double parse_quantity(std::string_view text, Dim d);

}  // namespace flexdem::cfg
