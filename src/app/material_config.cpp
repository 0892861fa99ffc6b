#include "app/material_config.hpp"

namespace flexdem::app {

void add_material_keys(cfg::Schema& s, const std::string& doc) {
  using cfg::Dim;
  s.table("material", doc);
  s.real("material.density", Dim::density).def(3980.0).gt(0).doc("Density rho.");
  s.real("material.shear_modulus", Dim::pressure).def(169e9).gt(0).doc("Shear modulus G.");
  s.real("material.poisson", Dim::none).def(0.23).ge(0).lt(0.5).doc("Poisson ratio nu.");
}

Material read_material(const cfg::Config& c) {
  Material m;
  m.density_kg_m3 = c.real("material.density");
  m.shear_modulus_Pa = c.real("material.shear_modulus");
  m.poisson = c.real("material.poisson");
  return m;
}

}  // namespace flexdem::app
