#include "app/generate_command.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>

#include "app/checkpoint_policy.hpp"
#include "app/generate_config.hpp"
#include "app/generate_outputs.hpp"
#include "app/interrupt.hpp"
#include "app/output_dir.hpp"
#include "core/parallel.hpp"
#include "core/version.hpp"
#include "specimen/generation.hpp"

namespace flexdem::app {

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
  if (c.integer("threads") > 0) parallel::set_threads(static_cast<int>(c.integer("threads")));
  // Everything that can be checked before work (app/generate_config.hpp, then what was drawn or
  // read: specimen/generation.hpp).
  specimen::Generation gen(read_generation(c), dir, wall0);
  const specimen::GenerationSpec& sp = gen.spec();
  if (resume) gen.resume(*resume);
  else gen.draw();
  if (!resume) {
    prepare_output_dir(dir, force);
    // A checkpoint left by an earlier run in this directory belongs to that run.
    std::error_code ec;
    std::filesystem::remove(dir + "/checkpoint.bin", ec);
    write_text_atomic(dir + "/config.resolved.toml",
                      c.resolved_toml({fmt::format("flexdem {} (commit {})", version(), git_commit()),
                                       "command: " + command_line}));
  }
  const auto& box = gen.box_m();
  fmt::print("flexdem generate: {} particles, d50,3 = {:.4g} um, solid volume {:.4g} mm^3, box "
             "{:.4g} x {:.4g} x {:.4g} mm, shell {:.3g} um, seed {}{}\n",
             gen.n(), gen.d50_m() * 1e6, gen.solid_volume_m3() * 1e9, box[0] * 1e3, box[1] * 1e3,
             box[2] * 1e3, sp.shell_m * 1e6, sp.seed, sp.import_csv ? " (imported packing)" : "");
  if (resume)
    fmt::print("resuming at step {} ({}) from {}\n", gen.state().step, gen.resume_point(),
               resume->name());

  // Checkpoints at the safe points of the compaction and of the relaxation; a stop (a signal,
  // checkpoint.stop_*) writes one first.
  CheckpointPolicy policy(c, gen.state().step, wall0);
  gen.run([&] {
    const auto act = policy.at(gen.state().step);
    if (act != CheckpointPolicy::none) gen.write_checkpoint();
    if (act == CheckpointPolicy::stop)
      throw Interrupted(policy.stopped_by(), dir, gen.state().step);
  });

  const GenerateOutputs out = write_generate_outputs(gen, dir);
  fmt::print("{}", out.summary);
  fmt::print("outputs in {}/: {}, specimen.vtp, specimen_bonds.vtp, summary.json, "
             "config.resolved.toml; plots: /usr/bin/python3 scripts/plot_specimen.py {}\n",
             dir, out.state_name, dir);
  if (sp.target_bonds > 0)
    fmt::print("NOTE: the bonding rule is relaxed (bond.target_bonds = {}): pairs are bonded up "
               "to a surface gap of {:.4g} um instead of the two shells' {:.4g} um (spec §3), to "
               "reach the requested bond count: the specimen does not follow the study's bonding "
               "rule.\n",
               sp.target_bonds, gen.bond_gap_m() * 1e6, 2 * sp.shell_m * 1e6);
  fmt::print("structure figures in {}/structure.json; plots: /usr/bin/python3 "
             "scripts/plot_structure.py {}\n", dir, dir);
  if (!gen.bounds_met()) {
    const specimen::CompactionReport& rep = gen.report();
    fmt::print(stderr,
               "flexdem generate: the specimen does NOT meet the bounds: max physical overlap "
               "{:.3g} r (bound {:.3g}), max residual force {:.3g} N (bound {:.3g}). It was "
               "written for inspection only.\n",
               rep.max_overlap_rel, sp.compaction.overlap_bound, rep.max_contact_force_N,
               sp.force_bound_N);
    return 4;
  }
  return 0;
}

}  // namespace flexdem::app
