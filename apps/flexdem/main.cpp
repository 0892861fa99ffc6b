// flexdem command line: parses arguments and dispatches to the library. No physics here.
#include <omp.h>

#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "app/bend_command.hpp"
#include "app/generate_command.hpp"
#include "app/run_command.hpp"
#include "core/errors.hpp"
#include "core/version.hpp"
#include "engine_bench.hpp"
#include "io/config.hpp"
#include "io/state_file.hpp"
#include "scene/scene.hpp"

namespace {

std::string joined(int argc, char** argv) {
  std::string s;
  for (int k = 0; k < argc; ++k) s += (k ? " " : "") + std::string(argv[k]);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace flexdem;
  CLI::App app{"flexdem: discrete element method for bonded particle composites and virtual "
               "micromechanical tests"};
  app.set_version_flag("--version", fmt::format("flexdem {} (commit {})", version(), git_commit()));
  app.require_subcommand(1);

  app::RunOptions run_opt;
  int threads = 0;
  auto add_common = [&](CLI::App* sub) {
    sub->add_option("--set", run_opt.overrides,
                    "Override a config key, e.g. --set bond.kn=5e14 --set run.dt=auto")
        ->type_name("KEY=VALUE")
        ->expected(1)
        ->take_all();
    sub->add_flag("--force", run_opt.force, "Write into an existing non-empty output directory");
    sub->add_option("--threads", threads, "OpenMP threads (overrides the config's threads)");
  };

  CLI::App* run = app.add_subcommand("run", "Run a scene described by a TOML config");
  run->add_option("config", run_opt.config_path, "Config file (TOML)")->required();
  run->add_option("-o,--output", run_opt.out_dir, "Output directory")->required();
  add_common(run);

  CLI::App* demo = app.add_subcommand(
      "demo", "Run the built-in demo: a bonded lattice beam in 3-point bending");
  demo->add_option("-o,--output", run_opt.out_dir, "Output directory")
      ->default_val("flexdem-demo");
  bool print_demo = false;
  demo->add_flag("--print-config", print_demo, "Print the demo's config and exit");
  add_common(demo);

  app::GenerateOptions gen_opt;
  CLI::App* gen = app.add_subcommand(
      "generate", "Generate a bonded specimen from a particle size distribution (spec §4)");
  gen->add_option("config", gen_opt.config_path, "Generator config (TOML)")->required();
  gen->add_option("-o,--output", gen_opt.out_dir, "Output directory")->required();
  gen->add_option("--set", gen_opt.overrides, "Override a config key, e.g. --set specimen.n=500")
      ->type_name("KEY=VALUE")
      ->expected(1)
      ->take_all();
  gen->add_flag("--force", gen_opt.force, "Write into an existing non-empty output directory");
  gen->add_option("--threads", threads, "OpenMP threads (overrides the config's threads)");

  app::BendOptions bend_opt;
  CLI::App* bend = app.add_subcommand("bend", "Virtual 3- and 4-point bending test (spec §5)");
  bend->add_option("config", bend_opt.config_path, "Bending config (TOML)")->required();
  bend->add_option("-o,--output", bend_opt.out_dir, "Output directory")->required();
  bend->add_option("--set", bend_opt.overrides, "Override a config key, e.g. --set run.dt=auto")
      ->type_name("KEY=VALUE")
      ->expected(1)
      ->take_all();
  bend->add_flag("--force", bend_opt.force, "Write into an existing non-empty output directory");
  bend->add_option("--threads", threads, "OpenMP threads (overrides the config's threads)");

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

  CLI::App* cref = app.add_subcommand(
      "config-reference", "Print the reference of every config key (Markdown)");
  bool cref_generate = false, cref_bend = false;
  cref->add_flag("--generate", cref_generate,
                 "The generator's config (flexdem generate) instead of the run config");
  cref->add_flag("--bend", cref_bend, "The bending test's config (flexdem bend)");

  CLI::App* info = app.add_subcommand("info", "Print statistics of a state file");
  std::string info_path;
  info->add_option("file", info_path, "State file")->required();

  CLI11_PARSE(app, argc, argv);
  run_opt.command_line = joined(argc, argv);
  if (threads > 0) {
    omp_set_num_threads(threads);
    run_opt.overrides.push_back(fmt::format("threads={}", threads));
    gen_opt.overrides.push_back(fmt::format("threads={}", threads));
    bend_opt.overrides.push_back(fmt::format("threads={}", threads));
  }
  bend_opt.command_line = run_opt.command_line;
  gen_opt.command_line = run_opt.command_line;

  try {
    if (*run) return app::run_command(run_opt);
    if (*demo) {
      if (print_demo) {
        fmt::print("{}", demo_config_toml());
        return 0;
      }
      run_opt.config_text = demo_config_toml();
      run_opt.config_name = "built-in demo config";
      run_opt.demo_report = true;
      return app::run_command(run_opt);
    }
    if (*gen) return app::generate_command(gen_opt);
    if (*bend) return app::bend_command(bend_opt);
    if (*bench_engine) return bench::run_engine_bench(bopt);
    if (*cref) {
      if (cref_bend)
        fmt::print("# flexdem bend configuration reference\n\n"
                   "Generated by `flexdem config-reference --bend` from the schema in "
                   "src/app/bend_command.cpp; do not edit by hand. How the test works: "
                   "docs/bending.md.\n\n{}",
                   app::bend_schema().markdown());
      else if (cref_generate)
        fmt::print("# flexdem generate configuration reference\n\n"
                   "Generated by `flexdem config-reference --generate` from the schema in "
                   "src/app/generate_command.cpp; do not edit by hand. How the generator works: "
                   "docs/generator.md.\n\n{}",
                   app::generate_schema().markdown());
      else
        fmt::print("# flexdem run configuration reference\n\n"
                   "Generated by `flexdem config-reference` from the schema in "
                   "src/scene/scene.cpp; do not edit by hand.\n\n{}",
                   scene_schema().markdown());
      return 0;
    }
    if (*info) {
      const io::StateFile f = io::read_state(info_path);
      fmt::print("{}: {} particles, {} bonds ({:.3f} per particle, coordination {:.3f}), time "
                 "{:.6g} s, step {}\n",
                 info_path, f.particles.size(), f.bonds.size(),
                 f.particles.size() ? static_cast<double>(f.bonds.size()) /
                                          static_cast<double>(f.particles.size())
                                    : 0.0,
                 f.particles.size() ? 2.0 * static_cast<double>(f.bonds.size()) /
                                          static_cast<double>(f.particles.size())
                                    : 0.0,
                 f.time_s, f.step);
      for (const auto& [k, v] : f.meta) fmt::print("  {} = {}\n", k, v);
      return 0;
    }
  } catch (const cfg::ConfigError& e) {
    fmt::print(stderr, "flexdem: error: {}\n", e.what());
    return 2;
  } catch (const InputError& e) {
    fmt::print(stderr, "flexdem: error: {}\n", e.what());
    return 2;
  } catch (const io::StateFileError& e) {
    fmt::print(stderr, "flexdem: error: {}\n", e.what());
    return 2;
  } catch (const NumericalError& e) {
    fmt::print(stderr, "flexdem: numerical failure: {}\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    fmt::print(stderr, "flexdem: error: {}\n", e.what());
    return 1;
  }
  return 0;
}
