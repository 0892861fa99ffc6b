#pragma once
// Runs the flexdem binary built with the tests and captures its output and exit status.
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <csignal>
#include <cstdint>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace flexdem::testing {

struct CliResult {
  int status;          // exit status, -1 when the process did not exit normally
  std::string output;  // stdout and stderr together
};

inline CliResult run_flexdem(const std::string& args) {
  const std::string cmd = std::string(FLEXDEM_BINARY) + " " + args + " 2>&1";
  std::FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p)) out += buf.data();
  const int st = pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

/// Starts flexdem with `args` (no shell in between), stdout and stderr appended to `log`; returns
/// its pid, or -1.
inline pid_t spawn_flexdem(const std::vector<std::string>& args, const std::string& log) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<std::string> all = {FLEXDEM_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, FLEXDEM_BINARY, &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

/// The whole file as bytes ("" when it cannot be read).
inline std::string slurp(const std::filesystem::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Waits until `path` exists (at most 6 s), `settle_us` more, then sends SIGINT to `pid` and waits
/// for it; returns the wait status.
inline int sigint_once_exists(pid_t pid, const std::filesystem::path& path, unsigned settle_us) {
  for (int k = 0; k < 600 && !std::filesystem::exists(path); ++k) usleep(10000);
  usleep(settle_us);
  kill(pid, SIGINT);
  int st = 0;
  waitpid(pid, &st, 0);
  return st;
}

/// What a kill-and-resume loop did.
struct KillReport {
  int kills = 0, starts = 0;
  bool finished = false;  // a start ran to the end before it could be killed
  bool failed = false;    // a start exited with a non-zero status (see the log)
};

/// The kill test of issue "Runs that survive": starts `fresh_args` (or `resume OUT --threads 1`
/// once OUT/checkpoint.bin exists), kills it with SIGKILL after a delay drawn from
/// [min_us, min_us + span_us) by a fixed-seed generator, calls `after_kill()` to check the
/// outputs, and goes on until `kills` kills were made or a start finished the run.
template <class F>
KillReport kill_and_resume(const std::vector<std::string>& fresh_args, const std::string& out,
                           const std::string& log, std::uint64_t seed, unsigned min_us,
                           unsigned span_us, int kills, F&& after_kill) {
  KillReport r;
  std::uint64_t rng = seed;
  while (r.kills < kills && r.starts < 10 * kills) {
    ++r.starts;
    const bool resume = std::filesystem::exists(std::filesystem::path(out) / "checkpoint.bin");
    const std::vector<std::string> args =
        resume ? std::vector<std::string>{"resume", out, "--threads", "1"} : fresh_args;
    const pid_t pid = spawn_flexdem(args, log);
    if (pid <= 0) {
      r.failed = true;
      return r;
    }
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    usleep(static_cast<useconds_t>(min_us + (rng >> 33) % span_us));
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) == 0) {
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      ++r.kills;
      after_kill();
    } else {
      r.finished = true;
      r.failed = !(WIFEXITED(st) && WEXITSTATUS(st) == 0);
      return r;
    }
  }
  return r;
}

}  // namespace flexdem::testing
