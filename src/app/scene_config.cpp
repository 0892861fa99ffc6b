#include "app/scene_config.hpp"

#include <cmath>

#include <fmt/format.h>

#include "app/lattice_config.hpp"
#include "app/material_config.hpp"
#include "app/strength_config.hpp"

namespace flexdem::app {

using cfg::Dim;

cfg::Schema scene_schema() {
  cfg::Schema s;
  s.integer("seed").def(1).ge(0).doc("Random seed (lattice jitter and radius spread). The same "
                                     "config, seed and thread count give bit-identical results.");
  s.integer("threads").def(0).ge(0).doc("Threads; 0 uses FLEXDEM_THREADS, else OMP_NUM_THREADS, else every CPU this process may use.");

  add_material_keys(s, "Particle and support material (spec §1). Default: alpha-alumina.");

  s.table("contact", "Hertz–Mindlin contacts between unbonded particles (spec §2).");
  s.real("contact.restitution", Dim::none).def(0.9).gt(0).le(1)
      .doc("Coefficient of restitution e; 1 means no damping.");
  s.real("contact.friction", Dim::none).def(0.5).ge(0).doc("Coulomb friction coefficient mu.");

  s.table("bond", "Potyondy–Cundall parallel bonds (spec §3).");
  s.real("bond.kn", Dim::stiffness_per_area).def(1e15).gt(0)
      .doc("Normal stiffness per unit area kn.");
  s.real("bond.kn_kt_ratio", Dim::none).def(1.16).gt(0)
      .doc("kn/kt; the reference study's table value is 1.16 (spec §3).");
  s.real("bond.radius", Dim::length).def(11e-6).gt(0).doc("Bond radius rb.");
  s.string("bond.create").def("contact_radius").choices({"contact_radius", "gap", "none"})
      .doc("Which pairs are bonded at the start: contact radii overlapping (spec §3), physical "
           "surface gap <= bond.max_gap, or none.");
  s.real("bond.max_gap", Dim::length).def(0.0).ge(0).doc("Largest surface gap bonded by the "
                                                         "\"gap\" rule.");
  s.boolean("bond.hertz").def(true).doc("Elastic Hertz normal force between bonded particles "
                                        "while their physical radii overlap (spec §2).");
  add_strength_keys(s);

  s.table("particles", "Where the particles come from.");
  s.string("particles.source").def("lattice").choices({"lattice", "file"})
      .doc("\"lattice\": built from [lattice]; \"file\": a flexdem state file.");
  s.string("particles.file").def("").doc("State file to read with source = \"file\" (relative "
                                         "paths are relative to the config file).");
  s.real("particles.shell", Dim::length).def(0.0).ge(0)
      .doc("Contact shell thickness s: contact radius = radius + s (spec §1). Lattice only.");

  add_lattice_keys(s, {40, 6, 6});

  s.table("body[]", "Rigid bodies (supports, walls): analytic cylinders with their axis along y, "
                    "and planes. Each moves at a prescribed velocity; its force and torque are "
                    "recorded every step.");
  s.string("body[].name").required().doc("Name used in outputs (series.csv columns).");
  s.string("body[].kind").def("cylinder").choices({"cylinder", "plane"}).doc("Shape.");
  s.vec3("body[].position", Dim::length).required()
      .doc("Cylinder: centre of its axis; plane: a point on it.");
  s.vec3("body[].velocity", Dim::velocity).def({0, 0, 0}).doc("Prescribed velocity.");
  s.real("body[].radius", Dim::length).def(100e-6).gt(0).doc("Cylinder radius.");
  s.real("body[].length", Dim::length).def(1e-3).gt(0).doc("Cylinder length along y.");
  s.vec3("body[].normal", Dim::none).def({0, 0, 1})
      .doc("Plane normal, pointing to the side where particles are (normalised on input).");
  s.real("body[].restitution", Dim::none).def(0.9).gt(0).le(1)
      .doc("Restitution of particle–body contacts.");
  s.real("body[].friction", Dim::none).def(0.0).ge(0).le(0)
      .doc("Friction against particles. Supports are frictionless (ideal rollers, spec §2); "
           "friction at supports is not implemented yet, so only 0 is accepted.");

  s.table("run", "Time stepping.");
  s.real_or_auto("run.dt", Dim::time).def("auto").gt(0)
      .doc("Time step, or \"auto\": safety x the stability bound of bonds and contacts "
           "(spec §5; ARCHITECTURE.md explains the bound).");
  s.real("run.dt_safety", Dim::none).def(0.3).gt(0).le(1)
      .doc("Safety factor applied to the stability bound with dt = \"auto\".");
  s.real("run.overlap_ref", Dim::none).def(0.01).gt(0).lt(1)
      .doc("Hertz stiffness for dt = \"auto\" is taken at this overlap (fraction of the smaller "
           "radius) or at the largest current overlap, whichever is larger.");
  s.integer("run.steps").def(0).ge(0).doc("Steps to run (used when run.duration is 0).");
  s.real("run.duration", Dim::time).def(0.0).ge(0)
      .doc("Simulated time to run; when > 0 it sets the number of steps.");
  s.real("run.radius_switch_time", Dim::time).def(0.0).ge(0)
      .doc("Contacts use contact radii until this time, physical radii after (spec §4.5).");

  s.table("neighbor", "Neighbour search.");
  s.real_or_auto("neighbor.skin", Dim::length).def("auto").gt(0)
      .doc("Verlet skin; the list is rebuilt when a particle moved more than skin/2. \"auto\": "
           "0.2 x the median radius.");

  s.table("damping", "Optional global damping (off by default).");
  s.real("damping.viscous_rate", Dim::rate).def(0.0).ge(0)
      .doc("Mass-proportional viscous damping rate gamma: F -= gamma m v, T -= gamma I w.");

  s.table("output", "What is written to the output directory.");
  s.integer("output.series_every").def(100).ge(1).doc("Steps between rows of series.csv.");
  s.integer("output.vtk_every").def(0).ge(0)
      .doc("Steps between VTK snapshots; 0 writes the first and last state only.");
  return s;
}

namespace {
Vec3 v3(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }
}  // namespace

SceneSpec read_scene(const cfg::Config& c) {
  SceneSpec sp;
  RunControl& run = sp.run;
  const std::string& src = c.source_name();
  sp.source_name = src;
  run.seed = static_cast<std::uint64_t>(c.integer("seed"));
  run.threads = static_cast<int>(c.integer("threads"));
  sp.material = read_material(c);

  for (std::size_t k = 0; k < c.count("body"); ++k) {
    const std::string b = fmt::format("body[{}].", k);
    SceneBody body;
    BodyShape& sh = body.shape;
    sh.name = c.string(b + "name");
    sh.kind = c.string(b + "kind") == "plane" ? BodyKind::plane : BodyKind::cylinder;
    sh.radius_m = c.real(b + "radius");
    sh.length_m = c.real(b + "length");
    Vec3 nrm = v3(c.vec3(b + "normal"));
    const double len = norm(nrm);
    if (sh.kind == BodyKind::plane && !(len > 0))
      throw cfg::ConfigError(fmt::format("{}: key '{}normal' = [0, 0, 0] is not a direction",
                                         src, b));
    sh.normal = nrm / len;
    sh.restitution = c.real(b + "restitution");
    sh.friction = c.real(b + "friction");
    for (const auto& other : sp.bodies)
      if (other.shape.name == sh.name)
        throw cfg::ConfigError(fmt::format("{}: key '{}name' = \"{}\" is used by two bodies", src,
                                           b, sh.name));
    body.position = v3(c.vec3(b + "position"));
    body.velocity = v3(c.vec3(b + "velocity"));
    sp.bodies.push_back(body);
  }
  sp.restitution = c.real("contact.restitution");
  sp.friction = c.real("contact.friction");

  sp.from_file = c.string("particles.source") == "file";
  if (!sp.from_file) {
    LatticeSpec& ls = sp.lattice;
    ls = read_lattice(c);
    ls.shell_m = c.real("particles.shell");
    ls.seed = run.seed;
    if (ls.shell_m >= ls.radius_m * (1 - 3 * ls.radius_spread))
      throw cfg::ConfigError(fmt::format(
          "{}: key 'particles.shell' = {:g} m must be smaller than the smallest radius ({:g} m)",
          src, ls.shell_m, ls.radius_m * (1 - 3 * ls.radius_spread)));
  } else {
    sp.particles_file = cfg::required_path(c, "particles.file", "particles.source = \"file\"");
  }

  sp.bond_rule = c.string("bond.create");
  sp.bond.kn_N_m3 = c.real("bond.kn");
  sp.bond.kt_N_m3 = sp.bond.kn_N_m3 / c.real("bond.kn_kt_ratio");
  sp.bond.radius_m = c.real("bond.radius");
  sp.bond.max_gap_m = c.real("bond.max_gap");
  sp.bond_hertz = c.boolean("bond.hertz");
  sp.strength = read_strength(c);
  // A state file read without strength.distribution keeps its strengths, as it did before runs
  // read [strength].
  sp.assign_strengths = !(sp.from_file && !c.present("strength.distribution"));
  sp.strength_seed = static_cast<std::uint64_t>(c.integer("strength.seed"));

  run.radius_switch_time_s = c.real("run.radius_switch_time");
  sp.skin_auto = c.is_auto("neighbor.skin");
  if (!sp.skin_auto) sp.skin_m = c.real("neighbor.skin");
  sp.viscous_damping_per_s = c.real("damping.viscous_rate");
  run.dt_auto = c.is_auto("run.dt");
  if (!run.dt_auto) sp.dt_s = c.real("run.dt");
  run.dt_safety = c.real("run.dt_safety");
  run.overlap_ref = c.real("run.overlap_ref");
  run.steps = c.integer("run.steps");
  run.duration_s = c.real("run.duration");
  if (run.duration_s > 0) run.steps = -1;  // resolved once dt is known (auto dt needs the engine)
  run.series_every = c.integer("output.series_every");
  run.vtk_every = c.integer("output.vtk_every");
  return sp;
}

}  // namespace flexdem::app
