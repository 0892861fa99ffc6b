#include "app/strength_config.hpp"

#include <fmt/format.h>

namespace flexdem::app {

void add_strength_keys(cfg::Schema& s) {
  using cfg::Dim;
  s.table("strength",
          "Bond strengths and failure (spec §8). A bond breaks when its largest normal stress "
          "T/A + |Ms| rb/I_b reaches sigma_c or its largest shear stress |Fs|/A + |Mn| rb/J "
          "reaches tau_c; the pair is then an ordinary Hertz–Mindlin contact (docs/failure.md).");
  s.string("strength.distribution").def("none")
      .choices({"none", "constant", "normal", "weibull", "file"})
      .doc("\"none\": bonds never break (the default; every earlier result stays as it was). "
           "\"constant\": every bond has sigma_c and tau_c. \"normal\": drawn per bond, mean "
           "sigma_c (tau_c), standard deviation strength.cv times the mean, truncated to "
           "positive values. \"weibull\": drawn per bond, modulus strength.weibull_m, scale "
           "sigma_c (tau_c). \"file\": the strengths stored in the specimen file.");
  s.real("strength.sigma_c", Dim::pressure).gt(0)
      .doc("Normal (tensile) strength: the value, the mean (normal) or the scale sigma_0 "
           "(weibull). Required unless the distribution is none or file.");
  s.real("strength.tau_c", Dim::pressure).gt(0)
      .doc("Shear strength, as sigma_c. Required unless the distribution is none or file.");
  s.real("strength.cv", Dim::none).def(0.1).ge(0)
      .doc("Normal distribution: standard deviation divided by the mean.");
  s.real("strength.weibull_m", Dim::none).gt(0)
      .doc("Weibull distribution: the modulus m. Required for distribution = \"weibull\".");
  s.integer("strength.seed").def(1).ge(0)
      .doc("Seed of the per-bond draws; the same seed gives the same strengths bit for bit.");
}

StrengthSpec read_strength(const cfg::Config& c) {
  StrengthSpec s;
  const std::string d = c.string("strength.distribution");
  using D = StrengthSpec::Distribution;
  s.distribution = d == "constant" ? D::constant
                   : d == "normal" ? D::normal
                   : d == "weibull" ? D::weibull
                   : d == "file"    ? D::file
                                    : D::none;
  if (s.distribution == D::none || s.distribution == D::file) return s;
  for (const char* key : {"strength.sigma_c", "strength.tau_c"})
    if (!c.present(key))
      throw cfg::ConfigError(fmt::format("{}: key '{}' [Pa] is required when "
                                         "strength.distribution = \"{}\"",
                                         c.source_name(), key, d));
  s.sigma_c_Pa = c.real("strength.sigma_c");
  s.tau_c_Pa = c.real("strength.tau_c");
  s.cv = c.real("strength.cv");
  if (s.distribution == D::weibull) {
    if (!c.present("strength.weibull_m"))
      throw cfg::ConfigError(fmt::format("{}: key 'strength.weibull_m' is required when "
                                         "strength.distribution = \"weibull\"",
                                         c.source_name()));
    s.weibull_m = c.real("strength.weibull_m");
  }
  return s;
}

}  // namespace flexdem::app
