// The [strength] keys (app/strength_config.hpp): bad input fails naming the file, the key, the
// value and the unit; good input is read in SI.
#include <gtest/gtest.h>

#include <string>

#include "app/strength_config.hpp"
#include "io/config.hpp"

namespace flexdem::app {
namespace {

using D = StrengthSpec::Distribution;

cfg::Schema strength_schema() {
  cfg::Schema s;
  add_strength_keys(s);
  return s;
}

std::string config_error(const std::string& toml) {
  try {
    const cfg::Config c = cfg::Config::from_string(toml, "test.toml", strength_schema());
    read_strength(c);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(StrengthConfig, bad_strength_input_names_the_key_the_value_and_the_unit) {
  std::string e = config_error("[strength]\ndistribution = \"constant\"\nsigma_c = 0\ntau_c = 1e6\n");
  EXPECT_NE(e.find("test.toml"), std::string::npos) << e;
  EXPECT_NE(e.find("strength.sigma_c"), std::string::npos) << e;
  EXPECT_NE(e.find("Pa"), std::string::npos) << e;
  EXPECT_NE(e.find("0"), std::string::npos) << e;
  e = config_error("[strength]\ndistribution = \"constant\"\nsigma_c = \"-3 MPa\"\ntau_c = 1e6\n");
  EXPECT_NE(e.find("strength.sigma_c"), std::string::npos) << e;
  EXPECT_NE(e.find("-3"), std::string::npos) << e;
  e = config_error("[strength]\ndistribution = \"gamma\"\n");
  EXPECT_NE(e.find("strength.distribution"), std::string::npos) << e;
  EXPECT_NE(e.find("gamma"), std::string::npos) << e;
  EXPECT_NE(e.find("weibull"), std::string::npos) << e;  // the choices are listed
  e = config_error("[strength]\ndistribution = \"weibull\"\nsigma_c = 1e6\ntau_c = 1e6\n"
                   "weibull_m = 0\n");
  EXPECT_NE(e.find("strength.weibull_m"), std::string::npos) << e;
  e = config_error("[strength]\ndistribution = \"weibull\"\nsigma_c = 1e6\ntau_c = 1e6\n");
  EXPECT_NE(e.find("strength.weibull_m"), std::string::npos) << e;
  EXPECT_NE(e.find("required"), std::string::npos) << e;
  e = config_error("[strength]\ndistribution = \"normal\"\nsigma_c = \"30 MPa\"\n");
  EXPECT_NE(e.find("strength.tau_c"), std::string::npos) << e;
  EXPECT_NE(e.find("[Pa]"), std::string::npos) << e;
  e = config_error("[strength]\ndistribution = \"normal\"\nsigma_c = 1e6\ntau_c = 1e6\ncv = -0.1\n");
  EXPECT_NE(e.find("strength.cv"), std::string::npos) << e;
  // Good input: MPa converted to Pa.
  EXPECT_EQ(config_error("[strength]\ndistribution = \"normal\"\nsigma_c = \"30 MPa\"\n"
                         "tau_c = \"20 MPa\"\n"),
            "");
  const cfg::Config c = cfg::Config::from_string(
      "[strength]\ndistribution = \"weibull\"\nsigma_c = \"30 MPa\"\ntau_c = \"20 MPa\"\n"
      "weibull_m = 12\n",
      "test.toml", strength_schema());
  const StrengthSpec s = read_strength(c);
  EXPECT_EQ(s.distribution, D::weibull);
  EXPECT_EQ(s.sigma_c_Pa, 30e6);
  EXPECT_EQ(s.tau_c_Pa, 20e6);
  EXPECT_EQ(s.weibull_m, 12);
}

}  // namespace
}  // namespace flexdem::app
