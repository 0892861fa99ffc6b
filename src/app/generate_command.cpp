#include "app/generate_command.hpp"

#include "core/parallel.hpp"

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>
#include <cmath>
#include <numbers>
#include <optional>
#include <filesystem>
#include <random>
#include <sstream>

#include <fmt/format.h>

#include "analysis/energy.hpp"
#include "analysis/particle_loads.hpp"
#include "analysis/voigt.hpp"
#include "analysis/structure.hpp"
#include "app/checkpoint_policy.hpp"
#include "app/interrupt.hpp"
#include "app/material_config.hpp"
#include "app/output_dir.hpp"
#include "core/errors.hpp"
#include "core/portable_math.hpp"
#include "core/version.hpp"
#include "integrate/time_step.hpp"
#include "io/checkpoint.hpp"
#include "io/checkpoint_state.hpp"
#include "io/json_writer.hpp"
#include "io/packing_csv.hpp"
#include "io/state_file.hpp"
#include "io/vtk.hpp"
#include "scene/bonding.hpp"
#include "specimen/compaction.hpp"
#include "specimen/packing_density.hpp"
#include "specimen/placement.hpp"
#include "specimen/psd.hpp"
#include "step/engine.hpp"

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

namespace {

// ---- checkpoint sections of a generate run (docs/checkpoints.md) ----
// Top-level stage of the run: the compaction (placement included) or the relaxation after
// bonding.
enum GenStage : std::int64_t { stage_compaction = 0, stage_relax = 1 };

void put_progress(io::CheckpointWriter& w, const specimen::CompactionProgress& p) {
  w.put_scalar("gen.c.phase", p.phase);
  w.put_scalar("gen.c.stages_done", p.stages_done);
  w.put_scalar("gen.c.iterations_done", p.iterations_done);
  w.put("gen.c.box", std::vector<double>{p.box_m[0], p.box_m[1], p.box_m[2]});
  w.put("gen.c.fire_f64", std::vector<double>{p.fire.dt_s, p.fire.dt0_s, p.fire.alpha});
  w.put("gen.c.fire_i64", std::vector<std::int64_t>{p.fire.n_pos, p.fire.iterations});
  const specimen::CompactionReport& r = p.rep;
  w.put("gen.c.rep_f64", std::vector<double>{r.box_m[0], r.box_m[1], r.box_m[2],
                                             r.max_overlap_rel, r.max_contact_force_N});
  w.put("gen.c.rep_i64", std::vector<std::int64_t>{r.touching_pairs, r.stages,
                                                   r.shell_iterations, r.core_iterations,
                                                   r.reached ? 1 : 0});
  w.put("gen.c.rep_stage_a_f64",
        std::vector<double>{r.stage_a_overlap_rel, r.stage_a_wall_overlap_rel,
                            static_cast<double>(r.stage_a_contact_pairs)});
}

std::vector<double> get_f64(const io::CheckpointReader& r, const std::string& name,
                            std::size_t n) {
  std::vector<double> v;
  r.get(name, v);
  if (v.size() != n)
    throw io::CheckpointError(fmt::format("{}: section '{}' holds {} values, expected {}",
                                          r.name(), name, v.size(), n));
  return v;
}

std::vector<std::int64_t> get_i64(const io::CheckpointReader& r, const std::string& name,
                                  std::size_t n) {
  std::vector<std::int64_t> v;
  r.get(name, v);
  if (v.size() != n)
    throw io::CheckpointError(fmt::format("{}: section '{}' holds {} values, expected {}",
                                          r.name(), name, v.size(), n));
  return v;
}

specimen::CompactionProgress get_progress(const io::CheckpointReader& r) {
  specimen::CompactionProgress p;
  p.phase = r.scalar_i64("gen.c.phase");
  if (p.phase < specimen::CompactionProgress::start ||
      p.phase > specimen::CompactionProgress::soft_cores)
    throw io::CheckpointError(fmt::format("{}: unknown compaction phase {}", r.name(), p.phase));
  p.stages_done = r.scalar_i64("gen.c.stages_done");
  p.iterations_done = r.scalar_i64("gen.c.iterations_done");
  const auto b = get_f64(r, "gen.c.box", 3);
  p.box_m = {b[0], b[1], b[2]};
  const auto ff = get_f64(r, "gen.c.fire_f64", 3);
  const auto fi = get_i64(r, "gen.c.fire_i64", 2);
  p.fire = FireState{ff[0], ff[1], ff[2], fi[0], fi[1]};
  const auto rf = get_f64(r, "gen.c.rep_f64", 5);
  const auto ri = get_i64(r, "gen.c.rep_i64", 5);
  specimen::CompactionReport& q = p.rep;
  q.box_m = {rf[0], rf[1], rf[2]};
  q.max_overlap_rel = rf[3], q.max_contact_force_N = rf[4];
  q.touching_pairs = ri[0], q.stages = ri[1], q.shell_iterations = ri[2];
  q.core_iterations = ri[3], q.reached = ri[4] != 0;
  if (r.has("gen.c.rep_stage_a_f64")) {  // absent in checkpoints of earlier versions
    const auto ra = get_f64(r, "gen.c.rep_stage_a_f64", 3);
    q.stage_a_overlap_rel = ra[0], q.stage_a_wall_overlap_rel = ra[1];
    q.stage_a_contact_pairs = static_cast<std::int64_t>(ra[2]);
  }
  return p;
}

}  // namespace

int generate_command(const GenerateOptions& opt) {
  const cfg::Schema schema = generate_schema();
  const cfg::Config c =
      opt.config_text.empty()
          ? cfg::Config::from_file(opt.config_path, schema, opt.overrides)
          : cfg::Config::from_string(opt.config_text, opt.config_name, schema, opt.overrides);
  install_interrupt_handlers();
  return run_generate(c, opt.out_dir, opt.force, opt.command_line);
}

int run_generate(const cfg::Config& c, const std::string& dir, bool force,
                 const std::string& command_line, const io::CheckpointReader* resume) {
  const auto wall0 = std::chrono::steady_clock::now();
  const std::string& src = c.source_name();
  if (c.integer("threads") > 0) parallel::set_threads(static_cast<int>(c.integer("threads")));

  // ---- everything that can be checked before work ----
  specimen::PsdSpec psd;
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
    throw InputError(fmt::format("{}: {}", src, e.what()));
  }
  const bool import_csv = c.string("specimen.source") == "csv";
  auto boxv = c.vec3("specimen.box");
  std::array<double, 3> box{boxv[0], boxv[1], boxv[2]};
  const double shell = c.real("specimen.shell");
  const std::uint64_t seed = static_cast<std::uint64_t>(c.integer("seed"));
  std::mt19937_64 rng(seed);
  Model m;
  const Material mat = read_material(c);
  m.materials.push_back(mat);
  m.finalize_pairs(1.0, 0.0);
  State s;
  std::vector<double> d;
  // A resumed run takes what the start drew or read from the checkpoint; the rest is recomputed
  // from the config exactly as the first start computed it.
  GenStage stage = stage_compaction;
  specimen::CompactionProgress prog;
  double wall_before = 0;
  if (resume) {
    const io::CheckpointReader& r = *resume;
    io::load_state(r, s);
    r.get("gen.diameters", d);
    std::istringstream rs(r.text("gen.rng"));
    rs >> rng;
    if (rs.fail()) throw io::CheckpointError(r.name() + ": section 'gen.rng' is malformed");
    const auto b = get_f64(r, "gen.box", 3);
    box = {b[0], b[1], b[2]};
    stage = static_cast<GenStage>(r.scalar_i64("gen.stage"));
    if (stage != stage_compaction && stage != stage_relax)
      throw io::CheckpointError(fmt::format("{}: unknown stage {}", r.name(),
                                            static_cast<std::int64_t>(stage)));
    prog = get_progress(r);
    wall_before = r.scalar_f64("gen.wall_s");
    if (d.size() != s.particles.size())
      throw io::CheckpointError(r.name() + ": 'gen.diameters' and the particles disagree in size");
  } else if (import_csv) {
    const std::string path = cfg::required_path(c, "import.file", "specimen.source = \"csv\"");
    const std::string u = c.string("import.length_unit");
    io::read_packing_csv(path, u == "mm" ? 1e-3 : u == "um" ? 1e-6 : 1.0, shell, mat.density_kg_m3,
                     s.particles);
    // Centre the physical envelope at the origin (the frame of the bending test, spec §5).
    Particles& p = s.particles;
    std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    for (std::size_t k = 0; k < p.size(); ++k) {
      const double q[3] = {p.x[k], p.y[k], p.z[k]};
      for (int a2 = 0; a2 < 3; ++a2)
        lo[a2] = std::min(lo[a2], q[a2] - p.radius[k]), hi[a2] = std::max(hi[a2], q[a2] + p.radius[k]);
    }
    const Vec3 centre{0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])};
    for (std::size_t k = 0; k < p.size(); ++k) p.set_pos(k, p.pos(k) - centre);
    if (c.boolean("import.box_from_particles"))
      for (int a2 = 0; a2 < 3; ++a2) box[a2] = hi[a2] - lo[a2];
    for (std::size_t k = 0; k < p.size(); ++k) d.push_back(2 * p.radius[k]);
  }
  const std::size_t n =
      import_csv || resume ? d.size() : static_cast<std::size_t>(c.integer("specimen.n"));
  for (int k = 0; k < 3; ++k)
    if (!(box[k] > 0))
      throw InputError(fmt::format("{}: key 'specimen.box' = [{:g}, {:g}, {:g}] m must be "
                                   "positive in every direction",
                                   src, box[0], box[1], box[2]));
  const double box_volume = box[0] * box[1] * box[2];
  if (!import_csv && !resume) {
    d = specimen::draw_diameters(psd, n, rng);
    const double target_volume = c.real("specimen.solid_volume");
    if (target_volume > 0) {
      if (target_volume >= box_volume)
        throw InputError(fmt::format(
            "{}: key 'specimen.solid_volume' = {:g} m^3 is not smaller than the box volume {:g} "
            "m^3 (specimen.box)",
            src, target_volume, box_volume));
      specimen::rescale_to_solid_volume(d, target_volume);
    }
  }
  double vsolid = 0, dmin = 1e300, dmax = 0;
  for (double x : d) vsolid += std::numbers::pi / 6 * x * x * x, dmin = std::min(dmin, x),
                     dmax = std::max(dmax, x);
  if (vsolid >= box_volume)
    throw InputError(fmt::format("{}: the particles' solid volume {:g} m^3 exceeds the box volume "
                                 "{:g} m^3 (specimen.box, specimen.n, psd)",
                                 src, vsolid, box_volume));
  if (!import_csv && shell >= 0.5 * dmin)
    throw InputError(fmt::format("{}: key 'specimen.shell' = {:g} m is not smaller than the "
                                 "smallest radius {:g} m",
                                 src, shell, 0.5 * dmin));
  if (dmax > *std::min_element(box.begin(), box.end()))
    throw InputError(fmt::format("{}: the box ({:g} x {:g} x {:g} m, specimen.box) is smaller "
                                 "than the largest particle ({:g} m)",
                                 src, box[0], box[1], box[2], dmax));
  // The packing-density cuboids depend only on the box and d50: check them before any work.
  const double d50 = specimen::mass_quantile(d, 0.5);
  std::vector<std::array<double, 3>> cuboids;
  {
    const std::vector<double> fr = c.real_list("packing.fractions");
    for (double f : fr)
      if (!(f > 0 && f <= 1))
        throw InputError(fmt::format("{}: key 'packing.fractions' holds {:g}: entries are "
                                     "fractions in (0, 1] of the box less the wall margins",
                                     src, f));
    try {
      cuboids = specimen::default_cuboids(box, d50);
    } catch (const std::invalid_argument& e) {
      throw InputError(fmt::format("{}: the box (specimen.box = [{:g}, {:g}, {:g}] m) is too "
                                   "small to measure the bulk packing density: every side must "
                                   "be longer than 4 d50,3 = {:g} m ({})",
                                   src, box[0], box[1], box[2], 4 * d50, e.what()));
    }
    if (!fr.empty()) {
      cuboids.clear();
      for (double f : fr) cuboids.push_back({f * (box[0] - 4 * d50), f * (box[1] - 4 * d50),
                                             f * (box[2] - 4 * d50)});
    }
  }
  if (!resume) {
    prepare_output_dir(dir, force);
    // A checkpoint left by an earlier run in this directory belongs to that run.
    std::error_code ec;
    std::filesystem::remove(dir + "/checkpoint.bin", ec);
    write_text_atomic(dir + "/config.resolved.toml",
                      c.resolved_toml({fmt::format("flexdem {} (commit {})", version(), git_commit()),
                                       "command: " + command_line}));
  }
  fmt::print("flexdem generate: {} particles, d50,3 = {:.4g} um, solid volume {:.4g} mm^3, box "
             "{:.4g} x {:.4g} x {:.4g} mm, shell {:.3g} um, seed {}{}\n",
             n, specimen::mass_quantile(d, 0.5) * 1e6, vsolid * 1e9, box[0] * 1e3, box[1] * 1e3,
             box[2] * 1e3, shell * 1e6, seed, import_csv ? " (imported packing)" : "");
  if (resume)
    fmt::print("resuming at step {} ({}) from {}\n", s.step,
               stage == stage_relax ? "relaxation after bonding"
               : prog.phase <= specimen::CompactionProgress::compress
                   ? fmt::format("compression stage {}", prog.stages_done + 1)
                   : prog.phase == specimen::CompactionProgress::final_shells
                         ? (c.string("generation.procedure") == "dynamic"
                                ? "settling at the target box"
                                : "relaxation with shells")
                   : prog.phase == specimen::CompactionProgress::soft_cores
                         ? "separation of the cores"
                         : "core relaxation",
               resume->name());

  // ---- checkpoints (at the safe points of the compaction and of the relaxation) ----
  CheckpointPolicy policy(c, s.step, wall0);
  std::vector<double> pd_f64;  // packing density of the relaxation stage: mean, per cuboid
  std::vector<double> pd_cub;  // its cuboids, flattened
  // Surface gap up to which pairs are bonded: two shells (spec §3), unless bond.target_bonds
  // relaxes it.
  const std::int64_t target_bonds = c.integer("bond.target_bonds");
  double bond_gap_m = 2 * shell;
  auto write_checkpoint = [&](GenStage st, const specimen::CompactionProgress& pr,
                              std::int64_t relax_done) {
    io::CheckpointWriter cw;
    cw.put_text("run.kind", "generate");
    cw.put_text("run.flexdem_version", version());
    io::save_state(cw, s);
    cw.put_scalar("gen.stage", static_cast<std::int64_t>(st));
    cw.put("gen.diameters", d);
    std::ostringstream rs;
    rs << rng;
    cw.put_text("gen.rng", rs.str());
    cw.put("gen.box", std::vector<double>{box[0], box[1], box[2]});
    put_progress(cw, pr);
    cw.put_scalar("gen.relax_done", relax_done);
    cw.put_scalar("gen.dt", m.dt_s);
    cw.put("gen.pd_f64", pd_f64);
    cw.put("gen.pd_cuboids", pd_cub);
    cw.put_scalar("gen.bond_gap", bond_gap_m);
    cw.put_scalar("gen.wall_s",
                  wall_before + std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                              wall0).count());
    cw.write_atomic(dir + "/checkpoint.bin");
  };
  auto safe_point = [&](GenStage st, const specimen::CompactionProgress& pr,
                        std::int64_t relax_done) {
    const auto act = policy.at(s.step);
    if (act != CheckpointPolicy::none) write_checkpoint(st, pr, relax_done);
    if (act == CheckpointPolicy::stop) throw Interrupted(policy.stopped_by(), dir, s.step);
  };

  specimen::CompactionParams cp;
  cp.overlap_bound = c.real("generation.overlap_bound");
  specimen::CompactionReport& rep = prog.rep;
  if (stage == stage_compaction) {
    if (import_csv) {
      // An imported packing is measured and bonded as it is: its overlaps are reported, not
      // fixed.
      specimen::physical_overlaps(m, s, rep.max_overlap_rel, rep.max_contact_force_N,
                                  rep.touching_pairs);
      rep.reached = rep.max_overlap_rel <= cp.overlap_bound;
      rep.box_m = box;
    } else {
      // ---- place ----
      const double scale = pmath::cbrt(c.real("specimen.initial_box_ratio") * vsolid / box_volume);
      const std::array<double, 3> box0{box[0] * scale, box[1] * scale, box[2] * scale};
      if (!resume) {
        specimen::place_random(d, shell, box0, mat.density_kg_m3, rng, s.particles);
        fmt::print("placed at random in {:.4g} x {:.4g} x {:.4g} mm (V_box/V_particles = {:g})\n",
                   box0[0] * 1e3, box0[1] * 1e3, box0[2] * 1e3,
                   c.real("specimen.initial_box_ratio"));
      }
      // ---- compress ----
      cp.target_box_m = box;
      cp.shell_modulus_Pa = c.real("generation.shell_modulus");
      cp.core_modulus_Pa = c.real("generation.core_modulus");
      cp.stage_strain = c.real("generation.stage_strain");
      cp.stage_iterations = static_cast<int>(c.integer("generation.stage_iterations"));
      cp.final_shell_iterations = static_cast<int>(c.integer("generation.final_shell_iterations"));
      cp.core_max_iterations = c.integer("generation.core_max_iterations");
      cp.procedure = c.string("generation.procedure") == "dynamic" ? specimen::Procedure::dynamic
                                                                   : specimen::Procedure::soft_shells;
      cp.walls_on_contact_radius = c.string("generation.walls") == "contact";
      cp.dynamic_stage_steps = static_cast<int>(c.integer("generation.dynamic_stage_steps"));
      cp.dynamic_final_steps = c.integer("generation.dynamic_final_steps");
      cp.dynamic_restitution = c.real("generation.dynamic_restitution");
      cp.dynamic_damping_per_s = c.real("generation.dynamic_damping");
      specimen::compact(m, s, box0, cp, prog, [&](const specimen::CompactionProgress& pr) {
        safe_point(stage_compaction, pr, 0);
      });
    }
  }

  // ---- measure, switch, bond ----
  specimen::PackingDensity pd;
  BondSpec bs;
  bs.kn_N_m3 = c.real("bond.kn");
  bs.kt_N_m3 = bs.kn_N_m3 / c.real("bond.kn_kt_ratio");
  bs.radius_m = c.real("bond.radius");
  bs.rule = "contact_radius";
  s.use_contact_radius = false;
  if (stage == stage_compaction) {
    pd = specimen::nested_cuboid_density(s.particles, Vec3{0, 0, 0}, cuboids);
    if (target_bonds > 0) {
      // The study's bond count at the cost of its bonding rule: bond the target_bonds closest
      // pairs by surface gap (docs/generator.md, "Matching the study's bond count").
      try {
        bond_gap_m = gap_for_bond_count(s.particles, static_cast<std::size_t>(target_bonds),
                                        0.5 * (dmin + dmax));
      } catch (const std::invalid_argument& e) {
        throw InputError(fmt::format("{}: key 'bond.target_bonds' = {}: no bonding gap up to a "
                                     "mean diameter gives that many bonds ({})",
                                     src, target_bonds, e.what()));
      }
      bs.rule = "gap";
      bs.max_gap_m = bond_gap_m;
    }
    create_bonds(m, s, bs);
    if (import_csv && target_bonds == 0) {
      // An imported packing may bring its own contact radii: report the widest gap bonded.
      const Particles& p = s.particles;
      bond_gap_m = 0;
      const Bonds& pb = s.bonds.parallel();
      for (std::size_t q = 0; q < pb.size(); ++q) {
        const auto i = pb.i[q], j = pb.j[q];
        bond_gap_m = std::max(bond_gap_m, norm(p.pos(j) - p.pos(i)) - p.radius[i] - p.radius[j]);
      }
    }
  } else {
    // The packing was measured before the bonds and the relaxation; the checkpoint kept it.
    resume->get("gen.pd_f64", pd_f64);
    resume->get("gen.pd_cuboids", pd_cub);
    if (resume->has("gen.bond_gap")) bond_gap_m = resume->scalar_f64("gen.bond_gap");
    if (pd_f64.empty() || pd_cub.size() != 3 * (pd_f64.size() - 1))
      throw io::CheckpointError(resume->name() + ": the packing-density sections are malformed");
    pd.mean = pd_f64[0];
    pd.density.assign(pd_f64.begin() + 1, pd_f64.end());
    for (std::size_t k = 0; k + 2 < pd_cub.size(); k += 3)
      pd.cuboids_m.push_back({pd_cub[k], pd_cub[k + 1], pd_cub[k + 2]});
  }
  pd_f64.assign(1, pd.mean);
  pd_f64.insert(pd_f64.end(), pd.density.begin(), pd.density.end());
  pd_cub.clear();
  for (const auto& q : pd.cuboids_m) pd_cub.insert(pd_cub.end(), q.begin(), q.end());
  const double force_bound = c.real("generation.force_bound");
  // ---- release: walls are gone; a brief damped relaxation with the bonds (spec §4.5) ----
  const std::int64_t relax_steps = c.integer("generation.relax_steps");
  if (relax_steps > 0) {
    m.viscous_damping_per_s = c.real("generation.relax_damping");
    m.bond_hertz = true;
    m.neighbor_skin_m = 0.1 * dmin;
    m.finalize_pairs(0.9, 0.0);
    std::int64_t done = 0;
    std::optional<Engine> eng;
    if (stage == stage_relax) {
      eng.emplace(m, s, Engine::Resume{});
      m.dt_s = resume->scalar_f64("gen.dt");
      done = resume->scalar_i64("gen.relax_done");
    } else {
      eng.emplace(m, s);
      m.dt_s = estimate_time_step(m, s, 0.3, 0.01).dt_s;
    }
    while (done < relax_steps) {
      eng->step();
      ++done;
      safe_point(stage_relax, prog, done);
    }
    for (std::size_t a2 = 0; a2 < s.particles.size(); ++a2) {
      s.particles.set_vel(a2, {0, 0, 0});
      s.particles.set_omega(a2, {0, 0, 0});
    }
    m.viscous_damping_per_s = 0;
  }
  const bool ok = rep.reached && rep.max_contact_force_N <= force_bound;

  // ---- write ----
  io::StateFile f;
  f.particles = s.particles;
  f.bonds = s.bonds;
  f.meta["flexdem_version"] = version();
  f.meta["git_commit"] = git_commit();
  f.meta["seed"] = std::to_string(seed);
  f.meta["box_m"] = fmt::format("{:.17g},{:.17g},{:.17g}", box[0], box[1], box[2]);
  f.meta["shell_m"] = fmt::format("{:.17g}", shell);
  f.meta["source"] = import_csv ? "csv" : "generate";
  if (!import_csv) {
    f.meta["procedure"] = c.string("generation.procedure");
    f.meta["walls"] = c.string("generation.walls");
  }
  f.meta["bond_max_gap_m"] = fmt::format("{:.17g}", bond_gap_m);
  if (target_bonds > 0) f.meta["bond_rule"] = "relaxed_to_target_bonds";
  f.meta["bounds_met"] = ok ? "true" : "false";
  // A specimen that misses the bounds is kept for inspection under another name, so that no
  // later step picks it up as if it were good.
  const std::string state_name = ok ? "specimen.state" : "specimen.rejected.state";
  io::write_state(dir + "/" + state_name, f);
  io::write_particles_vtp(dir + "/specimen.vtp", s.particles,
                          {{"compressive_force_N", 1, compressive_force(m, s)}});
  io::write_bonds_vtp(dir + "/specimen_bonds.vtp", s.particles, s.bonds);

  const double wall =
      wall_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const double nb = static_cast<double>(s.bonds.size()), np = static_cast<double>(n);
  std::string cub;
  for (std::size_t k = 0; k < pd.cuboids_m.size(); ++k)
    cub += (k ? ", " : "") + io::json_reals({pd.cuboids_m[k].begin(), pd.cuboids_m[k].end()}, 6);
  // Structure figures of the specimen as written (after the release): docs/generator.md.
  const Structure st = structure(s.particles, s.bonds.parallel(), box);
  write_text_atomic(dir + "/structure.json", structure_json(st));
  io::JsonObject j;
  j.integer("n_particles", n).integer("n_bonds", s.bonds.size());
  j.real("bonds_per_particle", nb / np, 6).real("coordination_number", 2 * nb / np, 6);
  j.real("solid_volume_m3", vsolid, 10);
  j.reals("box_m", {rep.box_m[0], rep.box_m[1], rep.box_m[2]}, 10);
  j.real("packing_density_bulk", pd.mean, 6).put("packing_density_cuboids_m", "[" + cub + "]");
  j.reals("packing_density_per_cuboid", pd.density, 10);
  j.real("packing_density_overall", vsolid / box_volume, 6);
  j.real("max_physical_overlap_rel", rep.max_overlap_rel, 6);
  j.real("max_residual_force_N", rep.max_contact_force_N, 6);
  j.integer("physically_touching_pairs", rep.touching_pairs).boolean("bounds_met", ok);
  j.real("d10_3_m", specimen::mass_quantile(d, 0.1), 6).real("d50_3_m", d50, 6);
  j.real("d90_3_m", specimen::mass_quantile(d, 0.9), 6);
  j.integer("compression_stages", rep.stages);
  j.integer("fire_iterations_shells", rep.shell_iterations);
  j.integer("fire_iterations_cores", rep.core_iterations).integer("seed", seed);
  j.text("state_hash", hash_hex(state_hash(s)));
  j.text("flexdem_version", version()).text("git_commit", git_commit());
  j.fixed("wall_time_s", wall, 3);
  j.real("bond_max_gap_m", bond_gap_m, 6).boolean("bond_rule_relaxed", target_bonds > 0);
  j.real("E_voigt_x_Pa", s.bonds.size() > 0 ? voigt_bound(m, s, box_volume).E_x_Pa : 0.0, 6);
  j.text("procedure", import_csv ? "import" : c.string("generation.procedure"));
  j.text("walls", c.string("generation.walls"));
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
  const std::string summary = j.str();
  write_text_atomic(dir + "/summary.json", summary);
  fmt::print("{}", summary);
  fmt::print("outputs in {}/: {}, specimen.vtp, specimen_bonds.vtp, summary.json, "
             "config.resolved.toml; plots: /usr/bin/python3 scripts/plot_specimen.py {}\n",
             dir, state_name, dir);
  if (target_bonds > 0)
    fmt::print("NOTE: the bonding rule is relaxed (bond.target_bonds = {}): pairs are bonded up "
               "to a surface gap of {:.4g} um instead of the two shells' {:.4g} um (spec §3), to "
               "reach the requested bond count: the specimen does not follow the study's bonding "
               "rule.\n",
               target_bonds, bond_gap_m * 1e6, 2 * shell * 1e6);
  fmt::print("structure figures in {}/structure.json; plots: /usr/bin/python3 "
             "scripts/plot_structure.py {}\n", dir, dir);
  if (!ok) {
    fmt::print(stderr,
               "flexdem generate: the specimen does NOT meet the bounds: max physical overlap "
               "{:.3g} r (bound {:.3g}), max residual force {:.3g} N (bound {:.3g}). It was "
               "written for inspection only.\n",
               rep.max_overlap_rel, cp.overlap_bound, rep.max_contact_force_N, force_bound);
    return 4;
  }
  return 0;
}

}  // namespace flexdem::app
