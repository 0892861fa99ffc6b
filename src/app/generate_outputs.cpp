#include "app/generate_outputs.hpp"

#include <fmt/format.h>

#include "analysis/energy.hpp"
#include "analysis/particle_loads.hpp"
#include "analysis/structure.hpp"
#include "analysis/voigt.hpp"
#include "app/output_dir.hpp"
#include "core/version.hpp"
#include "io/json_writer.hpp"
#include "io/state_file.hpp"
#include "io/vtk.hpp"

namespace flexdem::app {

GenerateOutputs write_generate_outputs(const specimen::Generation& g, const std::string& dir) {
  const specimen::GenerationSpec& sp = g.spec();
  const Model& m = g.model();
  const State& s = g.state();
  const auto& box = g.box_m();
  const bool ok = g.bounds_met();
  io::StateFile f;
  f.particles = s.particles;
  f.bonds = s.bonds;
  f.meta["flexdem_version"] = version();
  f.meta["git_commit"] = git_commit();
  f.meta["seed"] = std::to_string(sp.seed);
  f.meta["box_m"] = fmt::format("{:.17g},{:.17g},{:.17g}", box[0], box[1], box[2]);
  f.meta["shell_m"] = fmt::format("{:.17g}", sp.shell_m);
  f.meta["source"] = sp.import_csv ? "csv" : "generate";
  if (!sp.import_csv) {
    f.meta["procedure"] = sp.procedure;
    f.meta["walls"] = sp.walls;
  }
  f.meta["bond_max_gap_m"] = fmt::format("{:.17g}", g.bond_gap_m());
  if (sp.target_bonds > 0) f.meta["bond_rule"] = "relaxed_to_target_bonds";
  f.meta["bounds_met"] = ok ? "true" : "false";
  GenerateOutputs out;
  out.state_name = ok ? "specimen.state" : "specimen.rejected.state";
  io::write_state(dir + "/" + out.state_name, f);
  io::write_particles_vtp(dir + "/specimen.vtp", s.particles,
                          {{"compressive_force_N", 1, compressive_force(m, s)}});
  io::write_bonds_vtp(dir + "/specimen_bonds.vtp", s.particles, s.bonds);

  const double wall = g.wall_s();
  const specimen::CompactionReport& rep = g.report();
  const specimen::PackingDensity& pd = g.packing_density();
  const std::vector<double>& d = g.diameters();
  const double nb = static_cast<double>(s.bonds.size()), np = static_cast<double>(g.n());
  const double vsolid = g.solid_volume_m3(), box_volume = g.box_volume_m3();
  std::string cub;
  for (std::size_t k = 0; k < pd.cuboids_m.size(); ++k)
    cub += (k ? ", " : "") + io::json_reals({pd.cuboids_m[k].begin(), pd.cuboids_m[k].end()}, 6);
  // Structure figures of the specimen as written (after the release): docs/generator.md.
  const Structure st = structure(s.particles, s.bonds.parallel(), box);
  write_text_atomic(dir + "/structure.json", structure_json(st));
  io::JsonObject j;
  j.integer("n_particles", g.n()).integer("n_bonds", s.bonds.size());
  j.real("bonds_per_particle", nb / np, 6).real("coordination_number", 2 * nb / np, 6);
  j.real("solid_volume_m3", vsolid, 10);
  j.reals("box_m", {rep.box_m[0], rep.box_m[1], rep.box_m[2]}, 10);
  j.real("packing_density_bulk", pd.mean, 6).put("packing_density_cuboids_m", "[" + cub + "]");
  j.reals("packing_density_per_cuboid", pd.density, 10);
  j.real("packing_density_overall", vsolid / box_volume, 6);
  j.real("max_physical_overlap_rel", rep.max_overlap_rel, 6);
  j.real("max_residual_force_N", rep.max_contact_force_N, 6);
  j.integer("physically_touching_pairs", rep.touching_pairs).boolean("bounds_met", ok);
  j.real("d10_3_m", specimen::mass_quantile(d, 0.1), 6).real("d50_3_m", g.d50_m(), 6);
  j.real("d90_3_m", specimen::mass_quantile(d, 0.9), 6);
  j.integer("compression_stages", rep.stages);
  j.integer("fire_iterations_shells", rep.shell_iterations);
  j.integer("fire_iterations_cores", rep.core_iterations).integer("seed", sp.seed);
  j.text("state_hash", hash_hex(state_hash(s)));
  j.text("flexdem_version", version()).text("git_commit", git_commit());
  j.fixed("wall_time_s", wall, 3);
  j.real("bond_max_gap_m", g.bond_gap_m(), 6).boolean("bond_rule_relaxed", sp.target_bonds > 0);
  j.real("E_voigt_x_Pa", s.bonds.size() > 0 ? voigt_bound(m, s, box_volume).E_x_Pa : 0.0, 6);
  j.text("procedure", sp.import_csv ? "import" : sp.procedure).text("walls", sp.walls);
  j.integer("stage_a_contact_pairs", rep.stage_a_contact_pairs);
  j.real("stage_a_max_overlap_rel", rep.stage_a_overlap_rel, 6);
  j.real("stage_a_max_wall_penetration_rel", rep.stage_a_wall_overlap_rel, 6);
  j.real("coordination_number_inner", st.cn_inner, 6);
  j.real("coordination_number_surface", st.cn_surface, 6);
  j.real("inner_margin_m", st.inner_margin_m, 6).integer("n_particles_inner", st.n_inner);
  j.integer("n_particles_surface", st.n_surface);
  j.reals("fabric_eigenvalues", {st.fabric_eigen.values.begin(), st.fabric_eigen.values.end()}, 6);
  j.reals("fabric_xx_yy_zz", {st.fabric[0][0], st.fabric[1][1], st.fabric[2][2]}, 6);
  j.real("bond_gap_mean_m", st.gaps.mean_m, 6);
  out.summary = j.str();
  write_text_atomic(dir + "/summary.json", out.summary);
  return out;
}

}  // namespace flexdem::app
