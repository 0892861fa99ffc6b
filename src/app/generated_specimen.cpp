#include "app/generated_specimen.hpp"

#include <filesystem>

#include <fmt/format.h>

#include "app/generate_command.hpp"
#include "app/generate_config.hpp"
#include "app/resume_command.hpp"
#include "core/errors.hpp"

namespace flexdem::app {

std::string generate_specimen_for(const cfg::Config& c, const std::string& dir,
                                  const std::string& command_line, bool resume) {
  const std::string state = dir + "/specimen.state", ck = dir + "/checkpoint.bin";
  int rc = 0;
  std::string from;
  if (resume && std::filesystem::exists(state)) return state;
  if (resume && std::filesystem::exists(ck)) {
    // Generation was interrupted: continue it from its checkpoint with its own resolved config.
    const io::CheckpointReader r = read_run_checkpoint(ck, "generate");
    const cfg::Config gc =
        cfg::Config::from_file(dir + "/config.resolved.toml", generate_schema(), {});
    from = gc.source_name();
    rc = run_generate(gc, dir, true, command_line + " (specimen generation, resumed)", &r);
  } else {
    GenerateOptions g;
    g.config_path = cfg::required_path(c, "specimen.generator", "specimen.source = \"generate\"");
    g.out_dir = dir;
    g.overrides = c.string_list("specimen.generator_set");
    if (c.present("seed")) g.overrides.push_back(fmt::format("seed={}", c.integer("seed")));
    // The bending run's checkpoint policy covers its generation too (a step there is a FIRE
    // iteration; checkpoint.stop_at_step counts bending steps only).
    g.overrides.push_back(fmt::format("checkpoint.every_wall={:.17g}", c.real("checkpoint.every_wall")));
    g.overrides.push_back(
        fmt::format("checkpoint.stop_after_wall={:.17g}", c.real("checkpoint.stop_after_wall")));
    g.force = true;
    g.command_line = command_line + " (specimen generation)";
    from = g.config_path;
    rc = generate_command(g);
  }
  if (rc != 0)
    throw InputError(fmt::format("{}: the specimen generated from '{}' into {} does not meet the "
                                 "generator's bounds (see its summary.json); no bending test was "
                                 "run on it",
                                 c.source_name(), from, dir));
  return state;
}

}  // namespace flexdem::app
