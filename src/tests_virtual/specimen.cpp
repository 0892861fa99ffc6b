#include "tests_virtual/specimen.hpp"

#include <algorithm>
#include <cstdio>

#include <fmt/format.h>

#include "core/errors.hpp"
#include "io/state_file.hpp"
#include "scene/bonding.hpp"
#include "scene/lattice.hpp"

namespace flexdem::virtual_test {

namespace {
std::array<double, 3> parse_box_meta(const std::string& v) {
  std::array<double, 3> b{0, 0, 0};
  if (std::sscanf(v.c_str(), "%lf,%lf,%lf", &b[0], &b[1], &b[2]) != 3) return {0, 0, 0};
  return b;
}
}  // namespace

void configure_model(const SpecimenSpec& spec, Model& m) {
  if (m.materials.empty()) m.materials.push_back(spec.material);
  m.bond_hertz = spec.bonded_hertz;
  m.finalize_pairs(spec.restitution, spec.friction);
}

Specimen load_specimen(const SpecimenSpec& spec, Model& m, State& s, const std::string& generated) {
  using Src = SpecimenSpec::Source;
  const std::string& src = spec.source_name;
  Specimen out;
  out.kn_N_m3 = spec.kn_N_m3, out.kt_N_m3 = spec.kt_N_m3, out.rb_m = spec.rb_m;
  out.strength = spec.strength;
  std::array<double, 3>& box = out.box_m;
  if (spec.source == Src::lattice) {
    LatticeSpec ls = spec.lattice;
    ls.density_kg_m3 = m.materials[0].density_kg_m3;
    add_lattice(ls, s.particles);
    for (int k = 0; k < 3; ++k) box[k] = static_cast<double>(ls.n[k]) * ls.spacing_m;
    BondSpec bs;
    bs.kn_N_m3 = out.kn_N_m3, bs.kt_N_m3 = out.kt_N_m3, bs.radius_m = out.rb_m, bs.rule = "gap";
    bs.max_gap_m = spec.lattice_max_gap_m;
    create_bonds(m, s, bs);
  } else {
    io::StateFile f = io::read_state(spec.source == Src::generate ? generated : spec.file);
    s.particles = std::move(f.particles);
    s.bonds = std::move(f.bonds);
    if (f.meta.count("box_m")) box = parse_box_meta(f.meta["box_m"]);
    // The bond parameters come from this config, so one specimen serves a sweep over kn.
    Bonds& pb = s.bonds.parallel();
    for (std::size_t k = 0; k < pb.size(); ++k)
      pb.col[Bonds::Law::col_kn][k] = out.kn_N_m3, pb.col[Bonds::Law::col_kt][k] = out.kt_N_m3,
      pb.col[Bonds::Law::col_rb][k] = out.rb_m;
  }
  if (out.strength.distribution == StrengthSpec::Distribution::file && spec.source == Src::lattice)
    throw InputError(fmt::format("{}: strength.distribution = \"file\" needs a specimen file; "
                                 "a lattice beam has no stored strengths",
                                 src));
  assign_strengths(out.strength, spec.strength_seed, s.bonds.parallel());
  const auto& boxc = spec.box_m;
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
