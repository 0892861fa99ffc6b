#include "app/specimen_config.hpp"

#include "app/lattice_config.hpp"
#include "app/material_config.hpp"
#include "app/strength_config.hpp"

namespace flexdem::app {

void add_specimen_keys(cfg::Schema& s, std::array<std::int64_t, 3> lattice_n) {
  using cfg::Dim;
  s.integer("seed").ge(0)
      .doc("One seed for the whole test: when given, it seeds the bond strengths (in place of "
           "strength.seed) and, with specimen.source = \"generate\", the specimen's generation "
           "(in place of the generator config's seed), or a lattice's jitter, so a sweep over seed "
           "gives one specimen "
           "and one set of strengths per value (the Weibull statistics of docs/failure.md).");
  add_material_keys(s, "Particle and support material (spec §1). Default: alpha-alumina.");
  s.table("contact", "Hertz–Mindlin contacts between unbonded particles (spec §2).");
  s.real("contact.restitution", Dim::none).def(0.9).gt(0).le(1).doc("Coefficient of restitution.");
  s.real("contact.friction", Dim::none).def(0.5).ge(0)
      .doc("Friction between particles during loading (spec §2 default 0.5).");
  s.boolean("contact.bonded_hertz").def(true)
      .doc("Elastic Hertz normal force between bonded particles whose physical radii overlap "
           "(spec §2); false leaves the bonds alone, for checks of the bond model.");

  s.table("specimen", "The beam.");
  s.string("specimen.source").def("file").choices({"file", "generate", "lattice"})
      .doc("\"file\": a specimen written by flexdem generate; \"generate\": generate one first "
           "from the generator config specimen.generator (into DIR/specimen); \"lattice\": a "
           "bonded lattice beam from [lattice] (the exact-beam check of spec §6).");
  s.string("specimen.file").def("").doc("Specimen file (specimen.source = \"file\"); relative "
                                        "paths are relative to the config file.");
  s.string("specimen.generator").def("")
      .doc("Generator config, as for flexdem generate (specimen.source = \"generate\"); "
           "relative paths are relative to this config file.");
  s.string_list("specimen.generator_set").def(cfg::Value(std::vector<std::string>{}))
      .doc("Overrides for the generator config, as its --set would take them, e.g. "
           "[\"seed=2\", \"specimen.n=3000\"].");
  s.vec3("specimen.box", Dim::length).def({0, 0, 0})
      .doc("Nominal size [L, w, h] used in the formulas for E; [0, 0, 0]: the specimen's own "
           "(box_m of the file; n x spacing for a lattice).");
  add_lattice_keys(s, lattice_n);

  s.table("bond", "Bond parameters applied to every bond of the specimen (spec §3).");
  s.real("bond.kn", Dim::stiffness_per_area).def(1e15).gt(0).doc("Normal stiffness per area kn.");
  s.real("bond.kn_kt_ratio", Dim::none).def(1.16).gt(0).doc("kn/kt (spec §3: 1.16 in the study).");
  s.real("bond.radius", Dim::length).def(11e-6).gt(0).doc("Bond radius rb.");
  s.real("bond.lattice_max_gap", Dim::length).def(3e-6).ge(0)
      .doc("Lattice beams: bond every pair whose surface gap is at most this.");

  add_strength_keys(s);
}

virtual_test::SpecimenSpec read_specimen(const cfg::Config& c) {
  using Src = virtual_test::SpecimenSpec::Source;
  virtual_test::SpecimenSpec sp;
  sp.source_name = c.source_name();
  sp.material = read_material(c);
  sp.restitution = c.real("contact.restitution");
  sp.friction = c.real("contact.friction");
  sp.bonded_hertz = c.boolean("contact.bonded_hertz");
  sp.kn_N_m3 = c.real("bond.kn");
  sp.kt_N_m3 = sp.kn_N_m3 / c.real("bond.kn_kt_ratio");
  sp.rb_m = c.real("bond.radius");
  sp.strength = read_strength(c);
  const std::string source = c.string("specimen.source");
  sp.source = source == "lattice" ? Src::lattice : source == "generate" ? Src::generate : Src::file;
  if (sp.source == Src::lattice) {
    sp.lattice = read_lattice(c);
    // The test's seed, when given, seeds a lattice's jitter too.
    if (c.present("seed")) sp.lattice.seed = static_cast<std::uint64_t>(c.integer("seed"));
    sp.lattice_max_gap_m = c.real("bond.lattice_max_gap");
  } else if (sp.source == Src::file) {
    sp.file = cfg::required_path(c, "specimen.file", "specimen.source = \"file\"");
  }
  const std::int64_t strength_seed =
      c.present("seed") ? c.integer("seed") : c.integer("strength.seed");
  sp.strength_seed = static_cast<std::uint64_t>(strength_seed);
  const auto box = c.vec3("specimen.box");
  sp.box_m = {box[0], box[1], box[2]};
  return sp;
}

}  // namespace flexdem::app
