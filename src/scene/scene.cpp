#include "scene/scene.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "core/errors.hpp"
#include "io/state_file.hpp"

namespace flexdem {

namespace {

double median_radius(const Particles& p) {
  std::vector<double> r(p.radius.begin(), p.radius.end());
  if (r.empty()) return 0;
  std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
  return r[r.size() / 2];
}

}  // namespace

Scene build_scene(const SceneSpec& spec) {
  Scene sc;
  Model& m = sc.model;
  State& s = sc.state;
  sc.run = spec.run;
  const std::string& src = spec.source_name;
  m.materials.push_back(spec.material);
  for (const SceneBody& b : spec.bodies) {
    m.bodies.push_back(b.shape);
    BodyState bs;
    bs.position = b.position;
    bs.velocity = b.velocity;
    s.bodies.push_back(bs);
  }
  m.finalize_pairs(spec.restitution, spec.friction);

  if (!spec.from_file) {
    LatticeSpec ls = spec.lattice;
    ls.density_kg_m3 = spec.material.density_kg_m3;
    add_lattice(ls, s.particles);
  } else {
    io::StateFile f = io::read_state(spec.particles_file);
    s.particles = std::move(f.particles);
    s.bonds = std::move(f.bonds);
    s.use_contact_radius = f.use_contact_radius;
  }
  if (s.particles.size() == 0) throw InputError(fmt::format("{}: the scene has no particles", src));

  // A state file that brings bonds keeps them.
  if (spec.bond_rule != "none" && !(spec.from_file && s.bonds.size() > 0)) {
    BondSpec bs = spec.bond;
    bs.rule = spec.bond_rule;
    create_bonds(m, s, bs);
  }
  m.bond_hertz = spec.bond_hertz;
  // Bond strengths (spec §8, docs/failure.md), as in flexdem bend: "none" never breaks, "file"
  // keeps those of the state file.
  if (spec.strength.distribution == StrengthSpec::Distribution::file && !spec.from_file)
    throw InputError(fmt::format("{}: strength.distribution = \"file\" needs "
                                 "particles.source = \"file\" (a state file with strengths)",
                                 src));
  if (spec.assign_strengths) assign_strengths(spec.strength, spec.strength_seed, s.bonds.parallel());

  if (!spec.from_file) s.use_contact_radius = spec.run.radius_switch_time_s > 0;
  m.neighbor_skin_m = spec.skin_auto ? 0.2 * median_radius(s.particles) : spec.skin_m;
  m.viscous_damping_per_s = spec.viscous_damping_per_s;
  m.dt_s = spec.run.dt_auto ? 0.0 : spec.dt_s;
  sc.description = fmt::format("{} particles, {} bonds, {} bodies", s.particles.size(),
                               s.bonds.size(), m.bodies.size());
  return sc;
}

}  // namespace flexdem
