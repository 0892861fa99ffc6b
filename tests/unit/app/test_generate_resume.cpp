// Checkpoint and exact restart of `flexdem generate` (issue "Runs that survive"): a generation
// stopped in each of its phases (compression, core relaxation, relaxation after bonding) and
// resumed ends in a specimen bit-identical to one that never stopped, on 1 and on 2 threads; so
// does one stopped by SIGINT or killed 20 times with SIGKILL; a bending run stopped while it
// generates its specimen resumes there and ends as if it had never stopped.
#include <gtest/gtest.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include "support/temp_dir.hpp"
#include "io/checkpoint.hpp"
#include "io/state_file.hpp"
#include "support/cli.hpp"
#include "support/outputs.hpp"

namespace {

namespace fs = std::filesystem;
using flexdem::testing::run_flexdem;
using flexdem::testing::slurp;
using flexdem::testing::spawn_flexdem;
using flexdem::testing::expect_outputs_complete_or_absent;
using flexdem::testing::sigint_once_exists;

// 300 particles of the default PSD in a small cube (as in test_generate_command.cpp); about 23,000
// FIRE iterations and relaxation steps, a second of work.
constexpr const char* kSmall = R"(
seed = 7
[specimen]
n = 300
box = ["192 um", "192 um", "192 um"]
solid_volume = 3.9e-12
shell = "6 um"
[checkpoint]
every_wall = 0
)";

fs::path setup(const std::string& name) {
  const fs::path d = flexdem::test::temp_dir("flexdem-generate-resume-" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  std::ofstream(d / "small.toml") << kSmall;
  return d;
}

// summary.json without its wall-clock field.
std::string summary_without_wall_clock(const fs::path& dir) {
  std::istringstream in(slurp(dir / "summary.json"));
  std::string out, line;
  while (std::getline(in, line))
    if (line.find("wall_time_s") == std::string::npos) out += line + "\n";
  return out;
}

void expect_same_specimen(const fs::path& a, const fs::path& b) {
  ASSERT_TRUE(fs::exists(a / "specimen.state"));
  ASSERT_TRUE(fs::exists(b / "specimen.state")) << b;
  for (const char* name : {"specimen.state", "specimen.vtp", "specimen_bonds.vtp"})
    EXPECT_TRUE(slurp(a / name) == slurp(b / name)) << (b / name) << " differs";
  EXPECT_EQ(summary_without_wall_clock(a), summary_without_wall_clock(b));
}

std::int64_t summary_int(const fs::path& dir, const std::string& key) {
  const std::string s = slurp(dir / "summary.json");
  const auto k = s.find("\"" + key + "\": ");
  if (k == std::string::npos) return -1;
  return std::stoll(s.substr(k + key.size() + 4));
}

class GenerateResume : public ::testing::TestWithParam<int> {};

TEST_P(GenerateResume, stopped_in_every_phase_and_resumed_ends_in_a_bit_identical_specimen) {
  const int threads = GetParam();
  const fs::path d = setup("phases-" + std::to_string(threads));
  const std::string cfg = (d / "small.toml").string(), t = " --threads " + std::to_string(threads);
  const auto straight = run_flexdem("generate " + cfg + " -o " + (d / "straight").string() + t);
  ASSERT_EQ(straight.status, 0) << straight.output;
  // Steps = FIRE iterations (stage A with shells, then cores) + relaxation steps after bonding.
  const std::int64_t shells = summary_int(d / "straight", "fire_iterations_shells");
  const std::int64_t cores = summary_int(d / "straight", "fire_iterations_cores");
  ASSERT_GT(shells, 1000);
  ASSERT_GE(cores, 200);
  const std::int64_t relax = 1000;  // generation.relax_steps default
  // One stop per phase, each resumed run told where to stop next.
  const std::vector<std::pair<std::int64_t, std::string>> stops = {
      {shells / 4, "compression stage"},
      {shells + cores / 2, "core relaxation"},
      {shells + cores + relax / 2, "relaxation after bonding"}};
  const std::string out = (d / "split").string();
  const auto first = run_flexdem("generate " + cfg + " -o " + out + t +
                                 " --set checkpoint.stop_at_step=" + std::to_string(stops[0].first));
  ASSERT_EQ(first.status, 75) << first.output;
  EXPECT_NE(first.output.find("flexdem resume " + out), std::string::npos) << first.output;
  for (std::size_t k = 0; k < stops.size(); ++k) {
    EXPECT_FALSE(fs::exists(fs::path(out) / "specimen.state"));
    ASSERT_TRUE(fs::exists(fs::path(out) / "checkpoint.bin"));
    // Each resumed run starts in the phase of the previous stop and stops in the next one
    // (the last runs to the end).
    const bool last = k + 1 == stops.size();
    const auto next = run_flexdem(
        "resume " + out + t +
        (last ? "" : " --set checkpoint.stop_at_step=" + std::to_string(stops[k + 1].first)));
    ASSERT_EQ(next.status, last ? 0 : 75) << next.output;
    EXPECT_NE(next.output.find("(" + stops[k].second), std::string::npos)
        << "expected to resume in the " << stops[k].second << ":\n"
        << next.output;
  }
  expect_same_specimen(d / "straight", out);
}

INSTANTIATE_TEST_SUITE_P(Threads, GenerateResume, ::testing::Values(1, 2));

TEST(GenerateResumeDynamic, stopped_in_the_dynamic_compression_and_the_core_separation_resumes_exactly) {
  const fs::path d = setup("dynamic");
  const std::string cfg = (d / "small.toml").string();
  const std::string dyn = " --threads 2 --set generation.procedure=dynamic"
                          " --set generation.dynamic_stage_steps=100"
                          " --set generation.dynamic_final_steps=2000";
  const auto straight = run_flexdem("generate " + cfg + " -o " + (d / "straight").string() + dyn);
  ASSERT_EQ(straight.status, 0) << straight.output;
  // Time steps of the dynamic stage A; the core separation follows, with a safe point every 200
  // FIRE iterations (the spheres are pushed into the walls, so it runs at least once).
  const std::int64_t stage_a = summary_int(d / "straight", "fire_iterations_shells");
  ASSERT_GT(stage_a, 2000);
  const std::string out = (d / "split").string();
  const auto first = run_flexdem("generate " + cfg + " -o " + out + dyn +
                                 " --set checkpoint.stop_at_step=" + std::to_string(stage_a / 3));
  ASSERT_EQ(first.status, 75) << first.output;
  const auto second = run_flexdem("resume " + out + " --threads 1 --set checkpoint.stop_at_step=" +
                                  std::to_string(stage_a + 1));
  ASSERT_EQ(second.status, 75) << second.output;
  EXPECT_NE(second.output.find("(compression stage"), std::string::npos) << second.output;
  const auto last = run_flexdem("resume " + out + " --threads 2");
  ASSERT_EQ(last.status, 0) << last.output;
  EXPECT_NE(last.output.find("(separation of the cores"), std::string::npos) << last.output;
  expect_same_specimen(d / "straight", out);
}

TEST(GenerateInterrupt, sigint_writes_a_checkpoint_exits_130_and_the_resumed_run_matches) {
  const fs::path d = setup("sigint");
  const std::string cfg = (d / "small.toml").string();
  const auto straight = run_flexdem("generate " + cfg + " -o " + (d / "straight").string() +
                                    " --threads 1");
  ASSERT_EQ(straight.status, 0) << straight.output;
  const std::string out = (d / "split").string(), log = (d / "split.log").string();
  const pid_t pid = spawn_flexdem({"generate", cfg, "-o", out, "--threads", "1"}, log);
  ASSERT_GT(pid, 0);
  // Wait until the compression has begun (the resolved config is written first), then interrupt.
  const int st = sigint_once_exists(pid, fs::path(out) / "config.resolved.toml", 200000);
  ASSERT_TRUE(WIFEXITED(st)) << slurp(log);
  ASSERT_EQ(WEXITSTATUS(st), 130) << "finished before the signal? " << slurp(log);
  EXPECT_NE(slurp(log).find("flexdem resume " + out), std::string::npos) << slurp(log);
  ASSERT_TRUE(fs::exists(fs::path(out) / "checkpoint.bin"));
  const auto resumed = run_flexdem("resume " + out + " --threads 1");
  ASSERT_EQ(resumed.status, 0) << resumed.output;
  expect_same_specimen(d / "straight", out);
}

TEST(GenerateKill, twenty_sigkills_at_random_moments_and_resumes_end_in_the_same_specimen) {
  const fs::path d = setup("kill");
  const std::string cfg = (d / "small.toml").string();
  // A checkpoint at least every 500 steps (at the next safe point), so each start gets on; a
  // long relaxation after bonding (100,000 steps; each start lives 50-250 ms) gives time for 20
  // kills, with room for a faster engine.
  const std::vector<std::string> set = {"--threads", "1", "--set", "checkpoint.every_steps=500",
                                        "--set", "generation.relax_steps=100000"};
  std::vector<std::string> straight_args = {"generate", cfg, "-o", (d / "straight").string()};
  straight_args.insert(straight_args.end(), set.begin(), set.end());
  int st = 0;
  const pid_t sp = spawn_flexdem(straight_args, (d / "straight.log").string());
  waitpid(sp, &st, 0);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << slurp(d / "straight.log");

  const std::string out = (d / "killed").string(), log = (d / "killed.log").string();
  std::vector<std::string> fresh = {"generate", cfg, "-o", out, "--force"};
  fresh.insert(fresh.end(), set.begin(), set.end());
  // Fixed seed: the same 20 moments every time, 50 to 250 ms into each start.
  const auto rep = flexdem::testing::kill_and_resume(fresh, out, log, 54321, 50000, 200000, 20,
                                                     [&] { expect_outputs_complete_or_absent(out); });
  std::printf("%d SIGKILLs in %d starts\n", rep.kills, rep.starts);
  ASSERT_FALSE(rep.failed) << slurp(log);
  EXPECT_EQ(rep.kills, 20);
  if (!rep.finished) {
    const auto last = run_flexdem("resume " + out + " --threads 1");
    ASSERT_EQ(last.status, 0) << last.output;
  }
  expect_same_specimen(d / "straight", out);
}

// A small beam for bending, generated by the bending run itself.
constexpr const char* kBeam = R"(
seed = 3
[specimen]
n = 400
solid_volume = 6.75e-12
box = ["0.6 mm", "150 um", "150 um"]
shell = "6 um"
)";
constexpr const char* kBendOnGenerated = R"(
[specimen]
source = "generate"
generator = "beam.toml"
[test]
span = "0.5 mm"
dz_max = "0.5 um"
v_load = "20 mm/s"
ramp = 0.2
density_scale = 100
[output]
plots = false
[checkpoint]
every_wall = 0
[run]
record_every = 20
)";

TEST(BendGenerateResume, a_bending_run_stopped_while_generating_its_specimen_resumes_there) {
  const fs::path d = setup("bend");
  std::ofstream(d / "beam.toml") << kBeam;
  std::ofstream(d / "bend.toml") << kBendOnGenerated;
  const std::string cfg = (d / "bend.toml").string();
  const auto straight = run_flexdem("bend " + cfg + " -o " + (d / "straight").string() +
                                    " --threads 1");
  ASSERT_EQ(straight.status, 0) << straight.output;
  // The generator's own checkpoint keys stop it in its compression.
  const std::string out = (d / "split").string();
  const auto first = run_flexdem("bend " + cfg + " -o " + out + " --threads 1 --set "
                                 "'specimen.generator_set=[\"checkpoint.stop_at_step=5000\"]'");
  ASSERT_EQ(first.status, 75) << first.output;
  // The message names the bending run's directory, not its specimen's.
  EXPECT_NE(first.output.find("flexdem resume " + out + "\n"), std::string::npos) << first.output;
  EXPECT_TRUE(fs::exists(fs::path(out) / "specimen" / "checkpoint.bin"));
  EXPECT_FALSE(fs::exists(fs::path(out) / "checkpoint.bin"));
  const auto resumed = run_flexdem("resume " + out + " --threads 1");
  ASSERT_EQ(resumed.status, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("resuming at step"), std::string::npos) << resumed.output;
  expect_same_specimen(d / "straight" / "specimen", fs::path(out) / "specimen");
  for (const char* name : {"force_displacement.csv", "force_network.csv", "particles.pvd"})
    EXPECT_TRUE(slurp(d / "straight" / name) == slurp(fs::path(out) / name)) << name;
  const std::string a = slurp(d / "straight" / "result.json"), b = slurp(fs::path(out) / "result.json");
  const auto hash = [](const std::string& r) { return r.substr(r.find("\"state_hash\""), 40); };
  EXPECT_EQ(hash(a), hash(b));
  EXPECT_EQ(a.substr(0, a.find("\"wall_time_s\"")), b.substr(0, b.find("\"wall_time_s\"")));
}

TEST(GenerateResumeErrors, only_checkpoint_keys_may_change_on_resume) {
  const fs::path d = setup("keys");
  const auto r = run_flexdem("generate " + (d / "small.toml").string() + " -o " +
                             (d / "out").string() + " --set checkpoint.stop_at_step=100");
  ASSERT_EQ(r.status, 75) << r.output;
  const auto bad = run_flexdem("resume " + (d / "out").string() + " --set seed=8");
  EXPECT_EQ(bad.status, 2) << bad.output;
  EXPECT_NE(bad.output.find("only checkpoint.* keys"), std::string::npos) << bad.output;
}

}  // namespace
