#include "tests_virtual/specimen.hpp"

#include <algorithm>
#include <cstdio>

#include <fmt/format.h>

#include "core/errors.hpp"
#include "io/state_file.hpp"
#include "scene/bonding.hpp"
#include "scene/lattice.hpp"
#include "scene/material_config.hpp"

namespace flexdem::virtual_test {

namespace {
std::array<double, 3> parse_box_meta(const std::string& v) {
  std::array<double, 3> b{0, 0, 0};
  if (std::sscanf(v.c_str(), "%lf,%lf,%lf", &b[0], &b[1], &b[2]) != 3) return {0, 0, 0};
  return b;
}
}  // namespace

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

void configure_model(const cfg::Config& c, Model& m) {
  if (m.materials.empty()) m.materials.push_back(read_material(c));
  m.bond_hertz = c.boolean("contact.bonded_hertz");
  m.finalize_pairs(c.real("contact.restitution"), c.real("contact.friction"));
}

Specimen load_specimen(const cfg::Config& c, Model& m, State& s, const std::string& generated) {
  const std::string& src = c.source_name();
  Specimen out;
  out.kn_N_m3 = c.real("bond.kn");
  out.kt_N_m3 = out.kn_N_m3 / c.real("bond.kn_kt_ratio");
  out.rb_m = c.real("bond.radius");
  out.strength = read_strength(c);
  std::array<double, 3>& box = out.box_m;
  const std::string source = c.string("specimen.source");
  if (source == "lattice") {
    LatticeSpec ls = read_lattice(c);
    ls.density_kg_m3 = m.materials[0].density_kg_m3;
    if (c.present("seed")) ls.seed = static_cast<std::uint64_t>(c.integer("seed"));  // jitter
    add_lattice(ls, s.particles);
    for (int k = 0; k < 3; ++k) box[k] = static_cast<double>(ls.n[k]) * ls.spacing_m;
    BondSpec bs;
    bs.kn_N_m3 = out.kn_N_m3, bs.kt_N_m3 = out.kt_N_m3, bs.radius_m = out.rb_m, bs.rule = "gap";
    bs.max_gap_m = c.real("bond.lattice_max_gap");
    create_bonds(m, s, bs);
  } else {
    const std::string path =
        source == "generate" ? generated
                             : required_path(c, "specimen.file", "specimen.source = \"file\"");
    io::StateFile f = io::read_state(path);
    s.particles = std::move(f.particles);
    s.bonds = std::move(f.bonds);
    if (f.meta.count("box_m")) box = parse_box_meta(f.meta["box_m"]);
    // The bond parameters come from this config, so one specimen serves a sweep over kn.
    Bonds& pb = s.bonds.parallel();
    for (std::size_t k = 0; k < pb.size(); ++k)
      pb.col[Bonds::Law::col_kn][k] = out.kn_N_m3, pb.col[Bonds::Law::col_kt][k] = out.kt_N_m3,
      pb.col[Bonds::Law::col_rb][k] = out.rb_m;
  }
  if (out.strength.distribution == StrengthSpec::Distribution::file && source == "lattice")
    throw InputError(fmt::format("{}: strength.distribution = \"file\" needs a specimen file; "
                                 "a lattice beam has no stored strengths",
                                 src));
  const std::int64_t strength_seed =
      c.present("seed") ? c.integer("seed") : c.integer("strength.seed");
  assign_strengths(out.strength, static_cast<std::uint64_t>(strength_seed), s.bonds.parallel());
  const auto boxc = c.vec3("specimen.box");
  if (boxc[0] > 0 || boxc[1] > 0 || boxc[2] > 0) box = {boxc[0], boxc[1], boxc[2]};
  if (!(box[0] > 0 && box[1] > 0 && box[2] > 0))
    throw InputError(fmt::format("{}: the nominal specimen size is unknown: give specimen.box "
                                 "[L, w, h]",
                                 src));
  s.use_contact_radius = false;
  return out;
}

void scale_density(State& s, double factor) {
  for (std::size_t k = 0; k < s.particles.size(); ++k)
    s.particles.inv_mass[k] /= factor, s.particles.inv_inertia[k] /= factor;
}

std::array<double, 2> x_extent(const State& s) {
  double xmin = 1e300, xmax = -1e300;
  for (std::size_t k = 0; k < s.particles.size(); ++k)
    xmin = std::min(xmin, s.particles.x[k]), xmax = std::max(xmax, s.particles.x[k]);
  return {xmin, xmax};
}

}  // namespace flexdem::virtual_test
