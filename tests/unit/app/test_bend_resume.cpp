// Checkpoint and exact restart of `flexdem bend` (issue "Runs that survive"): a run stopped half
// way and resumed ends bit-identical to one that never stopped, on 1 and on 2 threads, and so do
// all its output files apart from wall-clock fields; SIGINT checkpoints and says how to resume.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include "support/temp_dir.hpp"
#include "app/interrupt.hpp"
#include "io/checkpoint.hpp"
#include "support/cli.hpp"
#include "support/outputs.hpp"

namespace {

namespace fs = std::filesystem;
using flexdem::testing::run_flexdem;
using flexdem::testing::slurp;
using flexdem::testing::spawn_flexdem;
using flexdem::testing::expect_outputs_complete_or_absent;
using flexdem::testing::sigint_once_exists;

// A small lattice beam in 3-point bending with contacts (friction) and damping, so that every
// kind of history (bond loads, tangential contact history, energy accumulators) is exercised.
constexpr const char* kConfig = R"(
[specimen]
source = "lattice"
[lattice]
n = [41, 4, 4]
jitter = 0.02
[contact]
friction = 0.5
[test]
span = "1.1 mm"
dz_max = "0.3 um"
v_load = "20 mm/s"
ramp = 0.2
density_scale = 100
snapshots = [0.3, 0.6, 1.0]
[damping]
viscous_rate = 1e5
[output]
plots = false
[checkpoint]
every_wall = 0
[run]
record_every = 20
)";

// result.json without the fields that measure wall time.
std::string result_without_wall_clock(const fs::path& dir) {
  std::istringstream in(slurp(dir / "result.json"));
  std::string out, line;
  while (std::getline(in, line))
    if (line.find("wall_time") == std::string::npos && line.find("steps_per_s") == std::string::npos &&
        line.find("stage_seconds") == std::string::npos)
      out += line + "\n";
  return out;
}

fs::path setup(const std::string& name) {
  const fs::path d = flexdem::test::temp_dir("flexdem-resume-test-" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  std::ofstream(d / "bend.toml") << kConfig;
  return d;
}

std::int64_t steps_of(const fs::path& dir) {
  const std::string r = slurp(dir / "result.json");
  const auto k = r.find("\"steps\": ");
  return std::stoll(r.substr(k + 9));
}

void expect_same_outputs(const fs::path& a, const fs::path& b) {
  EXPECT_EQ(result_without_wall_clock(a), result_without_wall_clock(b));
  for (const auto& entry : fs::directory_iterator(a)) {
    const std::string name = entry.path().filename().string();
    if (name == "result.json" || name == "checkpoint.bin" || name == "config.resolved.toml")
      continue;
    ASSERT_TRUE(fs::exists(b / name)) << name;
    EXPECT_TRUE(slurp(a / name) == slurp(b / name)) << name << " differs";
  }
}

class BendResume : public ::testing::TestWithParam<int> {};

TEST_P(BendResume, stopped_half_way_and_resumed_ends_bit_identical_to_an_uninterrupted_run) {
  const int threads = GetParam();
  const fs::path d = setup("half-" + std::to_string(threads));
  const std::string cfg = (d / "bend.toml").string();
  const std::string t = " --threads " + std::to_string(threads);
  const auto straight = run_flexdem("bend " + cfg + " -o " + (d / "straight").string() + t);
  ASSERT_EQ(straight.status, 0) << straight.output;
  const std::int64_t n = steps_of(d / "straight");
  ASSERT_GT(n, 100);
  const auto first = run_flexdem("bend " + cfg + " -o " + (d / "split").string() + t +
                                 " --set checkpoint.stop_at_step=" + std::to_string(n / 2));
  ASSERT_EQ(first.status, 75) << first.output;
  EXPECT_NE(first.output.find("flexdem resume " + (d / "split").string()), std::string::npos)
      << first.output;
  EXPECT_FALSE(fs::exists(d / "split" / "result.json"));
  const auto second = run_flexdem("resume " + (d / "split").string() + t);
  ASSERT_EQ(second.status, 0) << second.output;
  EXPECT_NE(second.output.find("resuming at step " + std::to_string(n / 2)), std::string::npos)
      << second.output;
  expect_same_outputs(d / "straight", d / "split");
}

INSTANTIATE_TEST_SUITE_P(Threads, BendResume, ::testing::Values(1, 2));

// Bond failure on (spec §8): normally distributed strengths low enough that bonds break from
// about a third of the way on, so the stop at half way falls in the middle of the fracture.
const std::string kFracture =
    " --set strength.distribution=normal --set strength.sigma_c=2MPa --set strength.tau_c=2MPa"
    " --set strength.cv=0.2";

std::size_t lines_of(const fs::path& f) {
  const std::string t = slurp(f);
  return static_cast<std::size_t>(std::count(t.begin(), t.end(), '\n'));
}

TEST_P(BendResume, with_bonds_breaking_a_run_stopped_half_way_ends_bit_identical_to_an_uninterrupted_one) {
  const int threads = GetParam();
  const fs::path d = setup("fracture-" + std::to_string(threads));
  const std::string cfg = (d / "bend.toml").string();
  const std::string t = " --threads " + std::to_string(threads) + kFracture;
  const auto straight = run_flexdem("bend " + cfg + " -o " + (d / "straight").string() + t);
  ASSERT_EQ(straight.status, 0) << straight.output;
  const std::int64_t n = steps_of(d / "straight");
  // The stop falls between the first and the last break (the run itself ends on the force drop).
  const std::string breaks = slurp(d / "straight" / "breaks.csv");
  ASSERT_GT(lines_of(d / "straight" / "breaks.csv"), 10u) << breaks;
  const auto first_step = std::stoll(breaks.substr(breaks.find('\n') + 1));
  const auto last_line = breaks.rfind('\n', breaks.size() - 2);
  const auto last_step = std::stoll(breaks.substr(last_line + 1));
  const std::int64_t stop = (first_step + last_step) / 2;
  ASSERT_LT(first_step, stop) << "no break before the stop";
  ASSERT_GT(last_step, stop) << "no break after the stop";
  ASSERT_LT(stop, n);
  const auto first = run_flexdem("bend " + cfg + " -o " + (d / "split").string() + t +
                                 " --set checkpoint.stop_at_step=" + std::to_string(stop));
  ASSERT_EQ(first.status, 75) << first.output;
  const auto second = run_flexdem("resume " + (d / "split").string() + " --threads " +
                                  std::to_string(threads));
  ASSERT_EQ(second.status, 0) << second.output;
  expect_same_outputs(d / "straight", d / "split");  // breaks.csv among them
}

TEST(BendFracture, one_and_two_threads_break_the_same_bonds_at_the_same_steps) {
  const fs::path d = setup("fracture-threads");
  const std::string cfg = (d / "bend.toml").string();
  for (int th : {1, 2}) {
    const auto r = run_flexdem("bend " + cfg + " -o " + (d / std::to_string(th)).string() +
                               " --threads " + std::to_string(th) + kFracture);
    ASSERT_EQ(r.status, 0) << r.output;
  }
  ASSERT_GT(lines_of(d / "1" / "breaks.csv"), 10u);
  EXPECT_TRUE(slurp(d / "1" / "breaks.csv") == slurp(d / "2" / "breaks.csv"));
  EXPECT_TRUE(slurp(d / "1" / "force_displacement.csv") ==
              slurp(d / "2" / "force_displacement.csv"));
  auto hash = [&](const std::string& th) {
    const std::string r = slurp(d / th / "result.json");
    return r.substr(r.find("\"state_hash\""), 40);
  };
  EXPECT_EQ(hash("1"), hash("2"));
  // The result records the failure settings and the count of broken bonds.
  const std::string r = slurp(d / "1" / "result.json");
  EXPECT_NE(r.find("\"strength_distribution\": \"normal\""), std::string::npos) << r;
  EXPECT_NE(r.find("\"n_broken_bonds\": " + std::to_string(lines_of(d / "1" / "breaks.csv") - 1)),
            std::string::npos)
      << r;
}

TEST(BendInterrupt, sigint_writes_a_checkpoint_exits_130_and_the_resumed_run_matches) {
  const fs::path d = setup("sigint");
  const std::string cfg = (d / "bend.toml").string();
  // Long enough to be caught running: unscaled masses (a 10 times smaller dt) and 3x the
  // displacement.
  const std::string longer = " --threads 1 --set test.density_scale=1 --set test.dz_max=1um";
  const auto straight = run_flexdem("bend " + cfg + " -o " + (d / "straight").string() + longer);
  ASSERT_EQ(straight.status, 0) << straight.output;

  const std::string out = (d / "split").string();
  const std::string log = (d / "split.log").string();
  const pid_t pid = spawn_flexdem({"bend", cfg, "-o", out, "--threads", "1", "--set",
                                   "test.density_scale=1", "--set", "test.dz_max=1um"},
                                  log);
  ASSERT_GT(pid, 0);
  // Interrupt once the loading has begun (the CSV exists).
  const int st = sigint_once_exists(pid, fs::path(out) / "force_displacement.csv", 300000);
  ASSERT_TRUE(WIFEXITED(st)) << slurp(log);
  EXPECT_EQ(WEXITSTATUS(st), 130) << slurp(log);
  EXPECT_NE(slurp(log).find("flexdem resume " + out), std::string::npos) << slurp(log);
  ASSERT_TRUE(fs::exists(fs::path(out) / "checkpoint.bin"));
  const auto resumed = run_flexdem("resume " + out + " --threads 1");
  ASSERT_EQ(resumed.status, 0) << resumed.output;
  expect_same_outputs(d / "straight", out);
}

// The static solver keeps no checkpoint: SIGINT stops it before its next Newton iteration, with
// the increments done in the CSV, no result.json, and a message that says so (exit 130).
TEST(BendInterrupt, sigint_stops_a_static_bend_before_its_next_newton_iteration_and_exits_130) {
  const fs::path d = setup("sigint-static");
  const std::string out = (d / "static").string(), log = (d / "static.log").string();
  // 20,000 increments: about 100 s uninterrupted, so the signal finds it running.
  const pid_t pid = spawn_flexdem({"bend", (d / "bend.toml").string(), "-o", out, "--threads",
                                   "1", "--set", "test.solver=static", "--set",
                                   "test.increments=20000"},
                                  log);
  ASSERT_GT(pid, 0);
  const auto t0 = std::chrono::steady_clock::now();
  const int st = sigint_once_exists(pid, fs::path(out) / "force_displacement.csv", 300000);
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(WIFEXITED(st)) << slurp(log);
  EXPECT_EQ(WEXITSTATUS(st), 130) << slurp(log);
  EXPECT_LT(waited, 30.0) << "the static solve did not stop soon after SIGINT";
  const std::string text = slurp(log);
  EXPECT_NE(text.find("interrupted (SIGINT) in increment"), std::string::npos) << text;
  EXPECT_NE(text.find("keeps no checkpoint"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(fs::path(out) / "result.json"));
  EXPECT_FALSE(fs::exists(fs::path(out) / "checkpoint.bin"));
  // The CSV holds the header and the increments before the one stopped in.
  EXPECT_GE(lines_of(fs::path(out) / "force_displacement.csv"), 2u);
}

// Runs the bend config of `d` straight, then again killed `kills` times with SIGKILL at moments
// drawn from `seed` (50 to 450 ms into each start) and resumed each time; both end alike.
// `set` holds the extra arguments of both runs; `check_straight` looks at the straight run.
void expect_kills_change_nothing(const fs::path& d, const std::vector<std::string>& set,
                                 unsigned seed, int kills,
                                 const std::function<void(const fs::path&)>& check_straight) {
  const std::string cfg = (d / "bend.toml").string();
  std::vector<std::string> straight_args = {"bend", cfg, "-o", (d / "straight").string()};
  straight_args.insert(straight_args.end(), set.begin(), set.end());
  const pid_t sp = spawn_flexdem(straight_args, (d / "straight.log").string());
  int st = 0;
  waitpid(sp, &st, 0);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << slurp(d / "straight.log");
  check_straight(d / "straight");

  const std::string out = (d / "killed").string(), log = (d / "killed.log").string();
  std::vector<std::string> fresh = {"bend", cfg, "-o", out, "--force"};
  fresh.insert(fresh.end(), set.begin(), set.end());
  const auto rep = flexdem::testing::kill_and_resume(fresh, out, log, seed, 50000, 400000, kills,
                                                     [&] { expect_outputs_complete_or_absent(out); });
  std::printf("%d SIGKILLs in %d starts\n", rep.kills, rep.starts);
  ASSERT_FALSE(rep.failed) << slurp(log);
  EXPECT_EQ(rep.kills, kills);
  if (!rep.finished) {
    const auto last = run_flexdem("resume " + out + " --threads 1");
    ASSERT_EQ(last.status, 0) << last.output;
  }
  expect_same_outputs(d / "straight", out);
}

// Checkpoints every 100 steps, so each kill loses little; unscaled masses and 10x the
// displacement give a run of several seconds, time to be killed many times.
const std::vector<std::string> kLongRun = {"--threads", "1", "--set", "test.density_scale=1",
                                           "--set", "test.dz_max=3um", "--set",
                                           "checkpoint.every_steps=100"};

TEST(BendKill, twenty_sigkills_at_random_moments_and_resumes_end_like_an_uninterrupted_run) {
  expect_kills_change_nothing(setup("kill"), kLongRun, 12345, 20, [](const fs::path&) {});
}

TEST(BendKill, eight_sigkills_during_fracture_and_resumes_end_like_an_uninterrupted_run) {
  std::vector<std::string> set = kLongRun;
  // Run to dz_max (no stop at the force drop), so the run lasts long enough for eight kills and
  // the broken pairs go on as contacts.
  for (const char* kv : {"strength.distribution=weibull", "strength.sigma_c=2MPa",
                         "strength.tau_c=2MPa", "strength.weibull_m=5", "test.stop_drop=0"})
    set.push_back("--set"), set.push_back(kv);
  expect_kills_change_nothing(setup("kill-fracture"), set, 777, 8, [](const fs::path& straight) {
    EXPECT_GT(lines_of(straight / "breaks.csv"), 10u) << "bonds should break during the run";
  });
}

TEST(BendNumericalFault, a_time_step_too_large_stops_naming_step_and_cause_and_keeps_the_checkpoint) {
  const fs::path d = setup("blowup");
  // 2.7 times the automatic step of this beam: the integration diverges within some 30 steps.
  const auto r = run_flexdem("bend " + (d / "bend.toml").string() + " -o " + (d / "out").string() +
                             " --threads 1 --set run.dt=6e-8 --set checkpoint.every_steps=5");
  EXPECT_EQ(r.status, 3) << r.output;
  EXPECT_NE(r.output.find("numerical failure: step "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("likely cause: time step too large"), std::string::npos) << r.output;
  // The last checkpoint written before the fault is intact.
  ASSERT_TRUE(fs::exists(d / "out" / "checkpoint.bin"));
  EXPECT_NO_THROW(flexdem::io::CheckpointReader::read((d / "out" / "checkpoint.bin").string()));
  EXPECT_FALSE(fs::exists(d / "out" / "result.json"));
}

TEST(BendInterrupt, a_second_sigint_aborts_at_once) {
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    flexdem::app::install_interrupt_handlers();
    std::raise(SIGINT);  // first: only noted
    if (flexdem::app::interrupt_signal() != SIGINT) _exit(3);
    std::raise(SIGINT);  // second: default action, the process dies
    _exit(4);
  }
  int st = 0;
  waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFSIGNALED(st)) << "exit status " << (WIFEXITED(st) ? WEXITSTATUS(st) : -1);
  EXPECT_EQ(WTERMSIG(st), SIGINT);
}

TEST(BendResumeErrors, missing_truncated_and_foreign_checkpoints_get_clear_messages) {
  const fs::path d = setup("errors");
  const auto none = run_flexdem("resume " + d.string());
  EXPECT_EQ(none.status, 2);
  EXPECT_NE(none.output.find("no checkpoint here"), std::string::npos) << none.output;
  std::ofstream(d / "checkpoint.bin") << "flexdem-ckpt";  // cut inside the magic
  const auto cut = run_flexdem("resume " + d.string());
  EXPECT_EQ(cut.status, 2);
  EXPECT_NE(cut.output.find("truncated checkpoint"), std::string::npos) << cut.output;
  std::ofstream(d / "checkpoint.bin") << "something else entirely";
  const auto other = run_flexdem("resume " + d.string());
  EXPECT_EQ(other.status, 2);
  EXPECT_NE(other.output.find("not a flexdem checkpoint"), std::string::npos) << other.output;
}

}  // namespace
