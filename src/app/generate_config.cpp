#include "app/generate_config.hpp"

#include <stdexcept>

#include <fmt/format.h>

#include "app/checkpoint_policy.hpp"
#include "app/material_config.hpp"
#include "core/errors.hpp"

namespace flexdem::app {

using cfg::Dim;

cfg::Schema generate_schema() {
  cfg::Schema s;
  s.integer("seed").def(1).ge(0).doc("Random seed: sizes and placement. The same seed gives a "
                                     "bit-identical specimen.");
  s.integer("threads").def(0).ge(0).doc("Threads; 0 uses FLEXDEM_THREADS, else OMP_NUM_THREADS, else every CPU this process may use.");

  add_material_keys(s, "Particle material (spec §1). Default: alpha-alumina.");

  s.table("psd", "Particle size distribution (spec §4.1).");
  s.string("psd.kind").def("lognormal").choices({"lognormal", "table"})
      .doc("\"lognormal\": log-normal in mass by psd.d50_3 and psd.sigma_ln; \"table\": "
           "cumulative mass fraction psd.table_Q3 at diameters psd.table_d.");
  s.real("psd.d50_3", Dim::length).def(31e-6).gt(0).doc("Mass median diameter d50,3.");
  s.real("psd.sigma_ln", Dim::none).def(0.1).gt(0).le(1)
      .doc("Spread: standard deviation of ln d (the study's narrow PSD: about 0.1).");
  s.real("psd.truncate_sigma", Dim::none).def(2.5).ge(0)
      .doc("Truncation of the log-normal at ln d50,3 +- this many sigma (0: none).");
  s.real_list("psd.table_d", Dim::length).def(std::vector<double>{})
      .doc("Diameters of the Q3 table, increasing.");
  s.real_list("psd.table_Q3", Dim::none).def(std::vector<double>{})
      .doc("Cumulative mass fractions at psd.table_d, from 0 to 1, non-decreasing.");
  s.real("psd.d_min", Dim::length).def(0.0).ge(0).doc("Extra lower truncation (0: none).");
  s.real("psd.d_max", Dim::length).def(0.0).ge(0).doc("Extra upper truncation (0: none).");

  s.table("specimen", "The specimen: particle count, target cuboid, shells (spec §4).");
  s.string("specimen.source").def("generate").choices({"generate", "csv"})
      .doc("\"generate\": draw, place and compress (spec §4.1-4.3); \"csv\": import a packing "
           "from import.file, then measure and bond it the same way.");
  s.integer("specimen.n").def(9500).ge(1).doc("Number of particles N.");
  s.real("specimen.solid_volume", Dim::none).def(0.0).ge(0)
      .doc("Target solid volume in m^3 (e.g. 1.51e-10 for 0.151 mm^3): the drawn sizes are "
           "rescaled to it; 0 keeps the drawn sizes.");
  s.vec3("specimen.box", Dim::length).def({4.27e-3, 235e-6, 256e-6})
      .doc("Target cuboid [L (x), w (y), h (z)]; the final box is the nominal specimen size.");
  s.real("specimen.shell", Dim::length).def(6e-6).ge(0)
      .doc("Contact shell s: contact radius = r + s; bonds join pairs whose contact radii "
           "overlap (spec §1, §3).");
  s.real("specimen.initial_box_ratio", Dim::none).def(132.0).gt(1)
      .doc("V_box / V_particles of the random placement (spec §4.2).");

  s.table("generation", "How the compression is done (docs/generator.md).");
  s.string("generation.procedure").def("soft_shells").choices({"soft_shells", "dynamic"})
      .doc("Compression: \"soft_shells\": soft shells, stiff core repulsion and FIRE "
           "relaxation after each affine stage; \"dynamic\": the study's procedure taken "
           "literally, the real Hertz law with damping on the contact radii and explicit time "
           "steps after each affine stage (docs/generator.md, \"Procedures\").");
  s.string("generation.walls").def("physical").choices({"physical", "contact"})
      .doc("What the box walls act on during compression: the physical radii (spec §4.3) or the "
           "contact radii (the physical spheres then fill a box two shells smaller, which "
           "implies physical overlaps at the study's solid fraction).");
  s.integer("generation.dynamic_stage_steps").def(200).ge(1)
      .doc("generation.procedure = \"dynamic\": time steps after each compression stage.");
  s.integer("generation.dynamic_final_steps").def(20000).ge(0)
      .doc("generation.procedure = \"dynamic\": at most this many time steps at the target box "
           "before the radius switch (fewer once the largest force is below 1e-7 N).");
  s.real("generation.dynamic_restitution", Dim::none).def(0.9).gt(0).le(1)
      .doc("generation.procedure = \"dynamic\": coefficient of restitution of the particle and "
           "wall contacts (spec §2: the study used 0.8-1).");
  s.real("generation.dynamic_damping", Dim::rate).def(0.0).ge(0)
      .doc("generation.procedure = \"dynamic\": extra mass-proportional damping rate (0: only "
           "the contact damping, as in the study).");
  s.real("generation.shell_modulus", Dim::pressure).def(1e7).gt(0)
      .doc("Young's modulus of the shells during compression (generation only).");
  s.real("generation.core_modulus", Dim::pressure).def(1e9).gt(0)
      .doc("Young's modulus of the generation-only repulsion of the physical cores, and of the "
           "walls, during compression.");
  s.real("generation.stage_strain", Dim::none).def(0.004).gt(0).lt(0.1)
      .doc("Linear shrink of the box per compression stage.");
  s.integer("generation.stage_iterations").def(60).ge(1)
      .doc("FIRE iterations per compression stage (at most).");
  s.integer("generation.final_shell_iterations").def(4000).ge(0)
      .doc("FIRE iterations at the target box before the shells are switched off.");
  s.real("generation.overlap_bound", Dim::none).def(1e-4).gt(0)
      .doc("Largest allowed physical overlap / smaller radius of the final specimen.");
  s.real("generation.force_bound", Dim::force).def(5e-5).gt(0)
      .doc("Largest allowed residual particle–particle contact force after the radius switch.");
  s.integer("generation.core_max_iterations").def(200000).ge(0)
      .doc("Cap on FIRE iterations of the core relaxation.");

  s.integer("generation.relax_steps").def(1000).ge(0)
      .doc("Damped steps after bonding with the walls removed (spec §4.5).");
  s.real("generation.relax_damping", Dim::rate).def(1e6).ge(0)
      .doc("Viscous damping rate of the relaxation after bonding.");

  s.table("import", "Importing a packing of your own (specimen.source = \"csv\").");
  s.string("import.file").def("").doc("CSV with columns x, y, z, r and optionally r_contact, one "
                                      "particle per line; a header line is allowed. Relative "
                                      "paths are relative to the config file.");
  s.string("import.length_unit").def("m").choices({"m", "mm", "um"})
      .doc("Unit of the numbers in the CSV.");
  s.boolean("import.box_from_particles").def(true)
      .doc("Nominal box = the bounding box of the physical spheres (true) or specimen.box "
           "(false). The packing is centred at the origin either way.");

  s.table("bond", "Bonds written into the specimen (the bending test may override kn, kt, rb).");
  s.real("bond.kn", Dim::stiffness_per_area).def(1e15).gt(0).doc("Normal stiffness per area.");
  s.real("bond.kn_kt_ratio", Dim::none).def(1.16).gt(0).doc("kn/kt (spec §3).");
  s.real("bond.radius", Dim::length).def(11e-6).gt(0).doc("Bond radius rb.");
  s.integer("bond.target_bonds").def(0).ge(0)
      .doc("0: bond every pair whose contact radii overlap (spec §3). N > 0: bond the N pairs "
           "with the smallest surface gaps instead, whatever that gap is, and say so in "
           "summary.json (bond_rule_relaxed, bond_max_gap_m): 63281 reproduces the study's "
           "bond count, which no packing reaches with its 12 um rule (docs/generator.md).");

  s.table("packing", "Bulk packing density by nested cuboids (spec §4.4).");
  s.real_list("packing.fractions", Dim::none).def(std::vector<double>{})
      .doc("Cuboid sides as fractions of the box less the wall margin; empty: the default of "
           "specimen/packing_density.hpp.");
  add_checkpoint_keys(s, "one FIRE iteration of the compaction or one time step of the "
                         "relaxation after bonding; checkpoints are written at safe points: "
                         "after each compression stage and every 200 FIRE iterations of the "
                         "final relaxations (docs/checkpoints.md)");
  return s;
}

specimen::GenerationSpec read_generation(const cfg::Config& c) {
  specimen::GenerationSpec g;
  g.source_name = c.source_name();
  specimen::PsdSpec& psd = g.psd;
  psd.kind = c.string("psd.kind");
  psd.d50_3_m = c.real("psd.d50_3");
  psd.sigma_ln = c.real("psd.sigma_ln");
  psd.truncate_sigma = c.real("psd.truncate_sigma");
  psd.table_d_m = c.real_list("psd.table_d");
  psd.table_Q3 = c.real_list("psd.table_Q3");
  psd.d_min_m = c.real("psd.d_min");
  psd.d_max_m = c.real("psd.d_max");
  try {
    specimen::validate(psd);
  } catch (const std::invalid_argument& e) {
    throw InputError(fmt::format("{}: {}", g.source_name, e.what()));
  }
  g.seed = static_cast<std::uint64_t>(c.integer("seed"));
  g.material = read_material(c);
  g.import_csv = c.string("specimen.source") == "csv";
  if (g.import_csv) {
    g.import_file = cfg::required_path(c, "import.file", "specimen.source = \"csv\"");
    const std::string u = c.string("import.length_unit");
    g.import_unit_m = u == "mm" ? 1e-3 : u == "um" ? 1e-6 : 1.0;
    g.box_from_particles = c.boolean("import.box_from_particles");
  }
  g.n = static_cast<std::size_t>(c.integer("specimen.n"));
  const auto box = c.vec3("specimen.box");
  g.box_m = {box[0], box[1], box[2]};
  g.solid_volume_m3 = c.real("specimen.solid_volume");
  g.shell_m = c.real("specimen.shell");
  g.initial_box_ratio = c.real("specimen.initial_box_ratio");
  specimen::CompactionParams& cp = g.compaction;
  cp.overlap_bound = c.real("generation.overlap_bound");
  cp.shell_modulus_Pa = c.real("generation.shell_modulus");
  cp.core_modulus_Pa = c.real("generation.core_modulus");
  cp.stage_strain = c.real("generation.stage_strain");
  cp.stage_iterations = static_cast<int>(c.integer("generation.stage_iterations"));
  cp.final_shell_iterations = static_cast<int>(c.integer("generation.final_shell_iterations"));
  cp.core_max_iterations = c.integer("generation.core_max_iterations");
  g.procedure = c.string("generation.procedure");
  g.walls = c.string("generation.walls");
  cp.procedure =
      g.procedure == "dynamic" ? specimen::Procedure::dynamic : specimen::Procedure::soft_shells;
  cp.walls_on_contact_radius = g.walls == "contact";
  cp.dynamic_stage_steps = static_cast<int>(c.integer("generation.dynamic_stage_steps"));
  cp.dynamic_final_steps = c.integer("generation.dynamic_final_steps");
  cp.dynamic_restitution = c.real("generation.dynamic_restitution");
  cp.dynamic_damping_per_s = c.real("generation.dynamic_damping");
  g.bond.kn_N_m3 = c.real("bond.kn");
  g.bond.kt_N_m3 = g.bond.kn_N_m3 / c.real("bond.kn_kt_ratio");
  g.bond.radius_m = c.real("bond.radius");
  g.target_bonds = c.integer("bond.target_bonds");
  g.packing_fractions = c.real_list("packing.fractions");
  g.force_bound_N = c.real("generation.force_bound");
  g.relax_steps = c.integer("generation.relax_steps");
  g.relax_damping_per_s = c.real("generation.relax_damping");
  return g;
}

}  // namespace flexdem::app
