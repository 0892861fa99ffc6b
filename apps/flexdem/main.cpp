// flexdem command line: parses arguments and dispatches to the library. No physics here.
#include "core/parallel.hpp"

#include <algorithm>
#include <cmath>
#include <array>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "analysis/structure.hpp"
#include "analysis/voigt.hpp"
#include "app/bend_command.hpp"
#include "app/bend_config.hpp"
#include "app/compress_command.hpp"
#include "app/compress_config.hpp"
#include "app/demo_command.hpp"
#include "app/generate_command.hpp"
#include "app/generate_config.hpp"
#include "app/huge_pages.hpp"
#include "app/interrupt.hpp"
#include "app/mpi_launch.hpp"
#include "app/resume_command.hpp"
#include "app/run_command.hpp"
#include "app/scene_config.hpp"
#include "app/sweep_command.hpp"
#include "core/errors.hpp"
#include "core/version.hpp"
#include "engine_bench.hpp"
#include "static_bench.hpp"
#include "io/checkpoint.hpp"
#include "io/config.hpp"
#include "io/state_file.hpp"

namespace {

std::string joined(int argc, char** argv) {
  std::string s;
  for (int k = 0; k < argc; ++k) s += (k ? " " : "") + std::string(argv[k]);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace flexdem;
  app::restart_with_huge_pages(argv);  // returns unless it restarts (app/huge_pages.hpp)
  CLI::App app{"flexdem: discrete element method for bonded particle composites and virtual "
               "micromechanical tests"};
  app.set_version_flag("--version", fmt::format("flexdem {} (commit {})", version(), git_commit()));
  app.require_subcommand(1);

  app::RunOptions run_opt;
  int threads = 0;
  // --set, --force and --threads, the same on every command that runs something.
  auto add_common = [&](CLI::App* sub, std::vector<std::string>& overrides, bool& force,
                        const std::string& set_help) {
    sub->add_option("--set", overrides, set_help)->type_name("KEY=VALUE")->expected(1)->take_all();
    sub->add_flag("--force", force, "Write into an existing non-empty output directory");
    sub->add_option("--threads", threads, "OpenMP threads (overrides the config's threads)");
  };

  CLI::App* run = app.add_subcommand("run", "Run a scene described by a TOML config");
  run->add_option("config", run_opt.config_path, "Config file (TOML)")->required();
  run->add_option("-o,--output", run_opt.out_dir, "Output directory")->required();
  add_common(run, run_opt.overrides, run_opt.force,
             "Override a config key, e.g. --set bond.kn=5e14 --set run.dt=auto");

  app::DemoOptions demo_opt;
  CLI::App* demo = app.add_subcommand(
      "demo", "The main job on a built-in default: generate a small bonded beam and run the "
              "3-point bending test on it (about 30 s on 2 cores)");
  demo->add_option("-o,--output", demo_opt.out_dir, "Output directory")
      ->default_val("flexdem-demo");
  bool print_demo = false;
  demo->add_flag("--print-config", print_demo, "Print the demo's two configs and exit");
  add_common(demo, demo_opt.overrides, demo_opt.force,
             "Override a key of the demo's bending config, e.g. --set test.dz_max=1um");

  app::GenerateOptions gen_opt;
  CLI::App* gen = app.add_subcommand(
      "generate", "Generate a bonded specimen from a particle size distribution (spec §4)");
  gen->add_option("config", gen_opt.config_path, "Generator config (TOML)")->required();
  gen->add_option("-o,--output", gen_opt.out_dir, "Output directory")->required();
  add_common(gen, gen_opt.overrides, gen_opt.force,
             "Override a config key, e.g. --set specimen.n=500");

  app::BendOptions bend_opt;
  CLI::App* bend = app.add_subcommand("bend", "Virtual 3- and 4-point bending test (spec §5)");
  bend->add_option("config", bend_opt.config_path, "Bending config (TOML)")->required();
  bend->add_option("-o,--output", bend_opt.out_dir, "Output directory")->required();
  add_common(bend, bend_opt.overrides, bend_opt.force,
             "Override a config key, e.g. --set run.dt=auto");

  app::CompressOptions compress_opt;
  CLI::App* compress = app.add_subcommand(
      "compress", "Virtual uniaxial compression or tension of a beam along x (docs/compression.md)");
  compress->add_option("config", compress_opt.config_path, "Compression config (TOML)")->required();
  compress->add_option("-o,--output", compress_opt.out_dir, "Output directory")->required();
  add_common(compress, compress_opt.overrides, compress_opt.force,
             "Override a config key, e.g. --set test.mode=tension");

  app::ResumeOptions resume_opt;
  CLI::App* resume = app.add_subcommand(
      "resume", "Continue an interrupted run from its newest checkpoint (docs/checkpoints.md)");
  resume->add_option("dir", resume_opt.dir, "Output directory of the run")->required();
  resume->add_option("--threads", threads, "OpenMP threads (results do not depend on it)");
  resume->add_option("--set", resume_opt.overrides,
                     "Change a checkpoint key for the rest of the run, e.g. --set "
                     "checkpoint.stop_at_step=200000 (other keys would break the exact "
                     "continuation and are refused)");

  app::SweepOptions sweep_opt;
  CLI::App* sweep = app.add_subcommand(
      "sweep", "Bending tests over the cartesian product of listed config values (docs/sweep.md)");
  sweep->add_option("config", sweep_opt.config_path, "Sweep file (TOML)")->required();
  sweep->add_option("-o,--output", sweep_opt.out_dir, "Output directory")->required();
  add_common(sweep, sweep_opt.overrides, sweep_opt.force,
             "Override a bending-config key in every case, e.g. --set run.dt=3e-10");
  sweep->add_flag("--dry-run", sweep_opt.dry_run, "Check every case's config and list the cases");

  CLI::App* bench = app.add_subcommand("bench", "Benchmarks that print figures");
  bench->require_subcommand(1);
  bench::EngineBenchOptions bopt;
  CLI::App* bench_engine = bench->add_subcommand(
      "engine", "Time the explicit engine on a ~9,500-sphere bonded beam, 1 and 2 threads");
  bench_engine->add_option("--steps", bopt.steps, "Timed steps per thread count")
      ->default_val(3000);
  bench_engine->add_option("--json", bopt.json_path, "Also write the JSON line to this file");
  bench_engine->add_option("--particles", bopt.particles, "Beam size in particles")
      ->default_val(9500);
  bench_engine->add_option("--specimen", bopt.specimen,
                           "Time this specimen (a state file) instead, bonded by the 12 um gap rule");
  bench_engine->add_flag("--failure-check", bopt.failure_check,
                         "Give every bond a finite strength that no load reaches, so the bond "
                         "stage runs its failure check (spec §8) without breaking anything");

  bench::StaticBenchOptions sbopt;
  CLI::App* bench_static = bench->add_subcommand(
      "static", "Time the quasi-static bending solve on beams of growing size (docs/static-solver.md)");
  bench_static->add_option("--sizes", sbopt.sizes,
                           "Beam sizes in particles, e.g. --sizes 10000 100000 1000000")
      ->default_val(std::vector<std::size_t>{10000})
      ->check(CLI::Range(std::size_t{100}, std::size_t{100000000}));
  bench_static->add_option("--linear-solver", sbopt.linear_solver,
                           "test.linear_solver: auto, cholesky, cg-gamg or cg-hypre")
      ->default_val("auto")
      ->check(CLI::IsMember({"auto", "cholesky", "cg-gamg", "cg-hypre"}));
  bench_static->add_option("--increments", sbopt.increments, "test.increments")
      ->default_val(10)
      ->check(CLI::PositiveNumber);
  bench_static->add_option("--json", sbopt.json_path, "Also write the JSON line to this file");

  CLI::App* cref = app.add_subcommand(
      "config-reference", "Print the reference of every config key (Markdown)");
  bool cref_generate = false, cref_bend = false, cref_compress = false;
  cref->add_flag("--generate", cref_generate,
                 "The generator's config (flexdem generate) instead of the run config");
  cref->add_flag("--bend", cref_bend, "The bending test's config (flexdem bend)");
  cref->add_flag("--compress", cref_compress, "The uniaxial test's config (flexdem compress)");

  CLI::App* info = app.add_subcommand(
      "info", "Print statistics of a state file or specimen, with its Voigt bound");
  std::string info_path;
  info->add_option("file", info_path, "State file")->required();

  CLI11_PARSE(app, argc, argv);
  run_opt.command_line = joined(argc, argv);
  if (threads > 0) {
    parallel::set_threads(threads);
    run_opt.overrides.push_back(fmt::format("threads={}", threads));
    gen_opt.overrides.push_back(fmt::format("threads={}", threads));
    bend_opt.overrides.push_back(fmt::format("threads={}", threads));
    compress_opt.overrides.push_back(fmt::format("threads={}", threads));
    sweep_opt.overrides.push_back(fmt::format("threads={}", threads));
    demo_opt.overrides.push_back(fmt::format("threads={}", threads));
    resume_opt.overrides.push_back(fmt::format("threads={}", threads));
  }
  sweep_opt.command_line = run_opt.command_line;
  demo_opt.command_line = run_opt.command_line;
  resume_opt.command_line = run_opt.command_line;
  bend_opt.command_line = run_opt.command_line;
  compress_opt.command_line = run_opt.command_line;
  gen_opt.command_line = run_opt.command_line;

  try {
    // Only the static bending solve is distributed; `bend` checks its solver itself, `resume`
    // its checkpoint (a static bend's resumes on several processes).
    for (const auto& [sub, name] :
         {std::pair{run, "flexdem run"}, std::pair{demo, "flexdem demo"},
          std::pair{gen, "flexdem generate"}, std::pair{compress, "flexdem compress"},
          std::pair{sweep, "flexdem sweep"},
          std::pair{bench_engine, "flexdem bench engine"}})
      if (*sub) app::refuse_mpi_launch(name);
    if (*run) return app::run_command(run_opt);
    if (*demo) {
      if (print_demo) {
        fmt::print("# ---- generator config (flexdem generate) ----\n{}\n"
                   "# ---- bending config (flexdem bend) ----\n{}",
                   app::demo_generator_toml(), app::demo_bend_toml());
        return 0;
      }
      return app::demo_command(demo_opt);
    }
    if (*gen) return app::generate_command(gen_opt);
    if (*bend) return app::bend_command(bend_opt);
    if (*compress) return app::compress_command(compress_opt);
    if (*sweep) return app::sweep_command(sweep_opt);
    if (*resume) return app::resume_command(resume_opt);
    if (*bench_engine) return bench::run_engine_bench(bopt);
    if (*bench_static) return bench::run_static_bench(sbopt);
    if (*cref) {
      if (cref_bend)
        fmt::print("# flexdem bend configuration reference\n\n"
                   "Generated by `flexdem config-reference --bend` from the schema in "
                   "src/app/bend_config.cpp; do not edit by hand. How the test works: "
                   "docs/bending.md.\n\n{}",
                   app::bend_schema().markdown());
      else if (cref_compress)
        fmt::print("# flexdem compress configuration reference\n\n"
                   "Generated by `flexdem config-reference --compress` from the schema in "
                   "src/app/compress_config.cpp; do not edit by hand. How the test works: "
                   "docs/compression.md.\n\n{}",
                   app::compress_schema().markdown());
      else if (cref_generate)
        fmt::print("# flexdem generate configuration reference\n\n"
                   "Generated by `flexdem config-reference --generate` from the schema in "
                   "src/app/generate_config.cpp; do not edit by hand. How the generator works: "
                   "docs/generator.md.\n\n{}",
                   app::generate_schema().markdown());
      else
        fmt::print("# flexdem run configuration reference\n\n"
                   "Generated by `flexdem config-reference` from the schema in "
                   "src/app/scene_config.cpp; do not edit by hand.\n\n{}",
                   app::scene_schema().markdown());
      return 0;
    }
    if (*info) {
      const io::StateFile f = io::read_state(info_path);
      const double np = static_cast<double>(f.particles.size());
      const double nb = static_cast<double>(f.bonds.size());
      fmt::print("{}: {} particles, {} bonds ({:.3f} per particle, coordination {:.3f}), time "
                 "{:.6g} s, step {}\n",
                 info_path, f.particles.size(), f.bonds.size(), np > 0 ? nb / np : 0.0,
                 np > 0 ? 2 * nb / np : 0.0, f.time_s, f.step);
      double rmin = 1e300, rmax = 0, vs = 0;
      for (double r : f.particles.radius)
        rmin = std::min(rmin, r), rmax = std::max(rmax, r), vs += 4.0 / 3.0 * 3.141592653589793 * r * r * r;
      if (np > 0)
        fmt::print("  diameters {:.4g} .. {:.4g} um, solid volume {:.6g} mm^3\n", 2e6 * rmin,
                   2e6 * rmax, vs * 1e9);
      for (const auto& [k, v] : f.meta) fmt::print("  {} = {}\n", k, v);
      // Failure state (docs/failure.md): broken bonds and the strengths, when there are any.
      {
        using L = Bonds::Law;
        // Bonds of more than one law: how many of each.
        std::size_t laws_used = 0;
        f.bonds.for_each([&](const auto& b) { laws_used += b.size() > 0; });
        if (laws_used > 1)
          f.bonds.for_each([&](const auto& b) {
            using BL = typename std::decay_t<decltype(b)>::Law;
            if (b.size() > 0) fmt::print("  {} bonds: {}\n", BL::name, b.size());
          });
        const std::size_t broken = f.bonds.broken();
        if (broken > 0) fmt::print("  {} of the bonds are broken (intact = 0)\n", broken);
        for (const auto& [c, name] : {std::pair{L::col_sigma_c, "sigma_c"},
                                     std::pair{L::col_tau_c, "tau_c"}}) {
          double lo = 1e300, hi = 0, sum = 0;
          std::size_t n = 0;
          for (double v : f.bonds.parallel().col[c])
            if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v), sum += v, ++n;
          if (n > 0)
            fmt::print("  strength {}: {} bonds finite, {:.4g} .. {:.4g} MPa, mean {:.4g} MPa\n",
                       name, n, lo * 1e-6, hi * 1e-6, sum / static_cast<double>(n) * 1e-6);
        }
      }
      const auto it = f.meta.find("box_m");
      std::array<double, 3> box{0, 0, 0};
      const bool has_box =
          it != f.meta.end() &&
          std::sscanf(it->second.c_str(), "%lf,%lf,%lf", &box[0], &box[1], &box[2]) == 3;
      if (has_box && f.bonds.parallel().size() > 0) {
        Model m;
        m.materials.push_back(Material{});
        m.finalize_pairs(1.0, 0.0);
        State s;
        s.particles = f.particles;
        s.bonds = f.bonds;
        const double V = box[0] * box[1] * box[2];
        fmt::print("  solid fraction {:.4f} of the box {:.4g} x {:.4g} x {:.4g} mm\n", vs / V,
                   box[0] * 1e3, box[1] * 1e3, box[2] * 1e3);
        fmt::print("  Voigt (affine) bound along x with the stored bond parameters (kn = {:.4g} "
                   "N/m^3, kt = {:.4g} N/m^3, rb = {:.4g} um): E_voigt = {:.4g} GPa\n",
                   f.bonds.parallel().col[Bonds::Law::col_kn][0],
                   f.bonds.parallel().col[Bonds::Law::col_kt][0],
                   f.bonds.parallel().col[Bonds::Law::col_rb][0] * 1e6,
                   voigt_bound(m, s, V).E_x_Pa * 1e-9);
      }
      if (has_box && np > 0)
        fmt::print("{}", structure_text(structure(f.particles, f.bonds.parallel(), box), "  "));
      return 0;
    }
  } catch (const app::Interrupted& e) {
    std::fflush(stdout);  // the message follows the output it refers to, also in a log
    fmt::print(stderr, "\nflexdem: {}\n", e.what());
    return e.exit_status();
  } catch (const io::CheckpointError& e) {
    std::fflush(stdout);
    fmt::print(stderr, "flexdem: error: {}\n", e.what());
    return 2;
  } catch (const cfg::ConfigError& e) {
    std::fflush(stdout);
    fmt::print(stderr, "flexdem: error: {}\n", e.what());
    return 2;
  } catch (const InputError& e) {
    std::fflush(stdout);
    fmt::print(stderr, "flexdem: error: {}\n", e.what());
    return 2;
  } catch (const io::StateFileError& e) {
    std::fflush(stdout);
    fmt::print(stderr, "flexdem: error: {}\n", e.what());
    return 2;
  } catch (const NumericalError& e) {
    std::fflush(stdout);
    fmt::print(stderr, "flexdem: numerical failure: {}\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fflush(stdout);
    fmt::print(stderr, "flexdem: error: {}\n", e.what());
    return 1;
  }
  return 0;
}
