#include "app/resume_command.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <fmt/format.h>

#include "app/bend_command.hpp"
#include "app/bend_config.hpp"
#include "app/generate_command.hpp"
#include "app/generate_config.hpp"
#include "app/interrupt.hpp"
#include "app/mpi_launch.hpp"
#include "app/sweep_command.hpp"
#include "core/errors.hpp"
#include "core/version.hpp"
#include "quasi_static/petsc_env.hpp"

namespace flexdem::app {

namespace fs = std::filesystem;

io::CheckpointReader read_run_checkpoint(const std::string& path, const std::string& kind) {
  io::CheckpointReader r = io::CheckpointReader::read(path);
  if (r.text("run.flexdem_version") != version())
    throw io::CheckpointError(fmt::format("{}: written by flexdem {}, this is flexdem {}; resume "
                                          "it with the version that wrote it",
                                          path, r.text("run.flexdem_version"), version()));
  const std::string k = r.text("run.kind");
  if (k != "bend" && k != "generate")
    throw io::CheckpointError(fmt::format("{}: a checkpoint of a '{}' run, which flexdem resume "
                                          "cannot continue",
                                          path, k));
  if (!kind.empty() && k != kind)
    throw io::CheckpointError(
        fmt::format("{}: a checkpoint of a '{}' run where a '{}' run was expected", path, k, kind));
  return r;
}

std::string resolved_command(const std::string& path, const std::string& fallback) {
  std::ifstream in(path);
  const std::string key = "# command: ";
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] != '#') break;  // the header comment ends at the first key
    if (line.compare(0, key.size(), key) == 0) return line.substr(key.size());
  }
  return fallback;
}

namespace {

/// Is DIR/config.resolved.toml a bending config? (Its schema accepts it.)
bool is_bend_config(const std::string& path) {
  if (!fs::exists(path)) return false;
  try {
    (void)cfg::Config::from_file(path, bend_schema(), {});
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace

int resume_command(const ResumeOptions& opt) {
  const std::string dir = opt.dir;
  for (const std::string& o : opt.overrides)
    if (o.rfind("checkpoint.", 0) != 0 && o.rfind("threads=", 0) != 0)
      throw InputError(fmt::format("flexdem resume: --set {}: only checkpoint.* keys (and "
                                   "--threads) may change when a run resumes; any other change "
                                   "would make the continued run differ from the one that was "
                                   "started. Start a new run for that",
                                   o));
  if (fs::exists(dir + "/sweep.resume")) {
    // A sweep: continue it from its own directory (finished cases are kept).
    refuse_mpi_launch("flexdem resume (of a sweep)");
    std::ifstream in(dir + "/sweep.resume");
    SweepOptions so;
    std::getline(in, so.config_path);
    for (std::string line; std::getline(in, line);)
      if (!line.empty()) so.overrides.push_back(line);
    so.overrides.insert(so.overrides.end(), opt.overrides.begin(), opt.overrides.end());
    so.out_dir = dir;
    so.resume = true;
    so.command_line = opt.command_line;
    return sweep_command(so);
  }
  const std::string ck = dir + "/checkpoint.bin", resolved = dir + "/config.resolved.toml";
  if (!fs::exists(ck)) {
    if (fs::exists(dir + "/specimen/checkpoint.bin") && is_bend_config(resolved)) {
      // A bending run stopped while it generated its specimen: finish that, then run the test.
      refuse_mpi_launch("flexdem resume (of a specimen's generation)");
      const cfg::Config c = cfg::Config::from_file(resolved, bend_schema(), opt.overrides);
      install_interrupt_handlers();
      run_bend(c, dir, true, opt.command_line, nullptr, true);
      return 0;
    }
    throw InputError(fmt::format("{}: no checkpoint here ({} is missing); a run writes one every "
                                 "checkpoint.every_wall (default 10 min) and when interrupted",
                                 dir, ck));
  }
  const io::CheckpointReader r = read_run_checkpoint(ck);
  // A static bend to fracture resumes on as many MPI processes as it is started on (the run
  // distributes itself again); every other run on one.
  const bool distributable = r.text("run.kind") == "bend" && r.has("static.increment");
  if (!distributable) refuse_mpi_launch("flexdem resume (of this run)");
  install_interrupt_handlers();
  if (distributable && launched_ranks() > 1 && quasi_static::mpi_rank() != 0) {
    // The other ranks go on in a private copy of what the run reads back (as flexdem bend's do,
    // app/bend_command.cpp): only rank 0 writes DIR.
    std::error_code ec;
    const fs::path scratch = fs::temp_directory_path(ec) /
                             fmt::format("flexdem-rank{}-{}", quasi_static::mpi_rank(), ::getpid());
    struct Remove {
      fs::path p;
      ~Remove() {
        std::error_code e;
        fs::remove_all(p, e);
      }
    } remove{scratch};
    fs::create_directories(scratch);
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string name = e.path().filename().string();
      if (e.is_regular_file() && (name.ends_with(".csv") || name.ends_with(".pvd") ||
                                  name == "checkpoint.bin" || name == "config.resolved.toml"))
        fs::copy_file(e.path(), scratch / name);
    }
    std::vector<std::string> overrides = opt.overrides;
    overrides.push_back("output.plots=false");
    const cfg::Config c = cfg::Config::from_file((scratch / "config.resolved.toml").string(),
                                                 bend_schema(), overrides);
    if (!std::freopen("/dev/null", "w", stdout))
      throw std::runtime_error("cannot silence the standard output of MPI rank " +
                               std::to_string(quasi_static::mpi_rank()));
    const io::CheckpointReader rs = read_run_checkpoint((scratch / "checkpoint.bin").string());
    run_bend(c, scratch.string(), true, opt.command_line, &rs);
    return 0;
  }
  if (r.text("run.kind") == "generate") {
    const cfg::Config c = cfg::Config::from_file(resolved, generate_schema(), opt.overrides);
    return run_generate(c, dir, true, opt.command_line, &r);
  }
  const cfg::Config c = cfg::Config::from_file(resolved, bend_schema(), opt.overrides);
  run_bend(c, dir, true, opt.command_line, &r);
  return 0;
}

}  // namespace flexdem::app
