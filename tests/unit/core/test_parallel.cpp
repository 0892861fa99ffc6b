// The thread team (core/parallel.hpp): every block runs exactly once whatever the team size and
// however many threads are running, sums over fixed blocks are bit-identical for any team size,
// nested loops and errors behave, and a loop does not wait for a thread that is not running.
#include "core/parallel.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "core/reduce.hpp"

namespace flexdem {
namespace {

TEST(ThreadTeam, every_block_runs_exactly_once_for_any_team_size_and_loop_size) {
  for (int team : {1, 2, 3, 5}) {
    parallel::ScopedThreads st(team);
    EXPECT_EQ(parallel::threads(), team);
    for (std::size_t n : {0u, 1u, 2u, 3u, 7u, 64u, 1000u, 70000u}) {
      std::vector<std::atomic<int>> hits(n);
      for (int rep = 0; rep < 3; ++rep) parallel::for_each_block(n, [&](std::size_t b) { ++hits[b]; });
      for (std::size_t b = 0; b < n; ++b)
        ASSERT_EQ(hits[b].load(), 3) << "team " << team << ", n " << n << ", block " << b;
    }
  }
}

TEST(ThreadTeam, loops_larger_than_a_share_word_run_in_units_of_blocks) {
  // More than 65,535 blocks per share: blocks are grouped into units, still each once.
  parallel::ScopedThreads st(2);
  const std::size_t n = 300'001;
  std::vector<std::uint8_t> hits(n, 0);
  parallel::for_each_block(n, [&](std::size_t b) { ++hits[b]; });
  std::size_t wrong = 0;
  for (auto h : hits) wrong += h != 1;
  EXPECT_EQ(wrong, 0u);
}

TEST(ThreadTeam, deterministic_sum_is_bit_identical_for_any_team_size) {
  // Terms of mixed magnitude make the sum depend on the order of additions: the fixed blocks keep
  // that order the same whichever thread adds which block.
  const std::size_t n = 200'000;
  std::vector<double> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = std::sin(0.37 * static_cast<double>(i)) * std::pow(10.0, static_cast<double>(i % 17) - 8);
  auto sum = [&] {
    return deterministic_sum<1>(n, [&](std::size_t i, std::array<double, 1>& a) { a[0] += v[i]; })[0];
  };
  double one;
  {
    parallel::ScopedThreads st(1);
    one = sum();
  }
  for (int team : {2, 3, 4}) {
    parallel::ScopedThreads st(team);
    for (int rep = 0; rep < 5; ++rep) EXPECT_EQ(sum(), one) << "team " << team;
  }
}

TEST(ThreadTeam, a_loop_inside_a_block_runs_serially_on_that_thread) {
  parallel::ScopedThreads st(2);
  std::vector<std::atomic<int>> inner(16 * 8);
  parallel::for_each_block(16, [&](std::size_t b) {
    const auto self = std::this_thread::get_id();
    parallel::for_each_block(8, [&](std::size_t c) {
      EXPECT_EQ(std::this_thread::get_id(), self);
      ++inner[b * 8 + c];
    });
  });
  for (auto& h : inner) EXPECT_EQ(h.load(), 1);
}

TEST(ThreadTeam, an_exception_in_a_block_reaches_the_caller_and_the_team_keeps_working) {
  parallel::ScopedThreads st(2);
  std::atomic<int> ran{0};
  EXPECT_THROW(parallel::for_each_block(100,
                                        [&](std::size_t b) {
                                          ++ran;
                                          if (b == 77) throw std::runtime_error("block 77");
                                        }),
               std::runtime_error);
  EXPECT_EQ(ran.load(), 100);  // the other blocks still ran: the loop finished before rethrowing
  std::atomic<int> again{0};
  parallel::for_each_block(100, [&](std::size_t) { ++again; });
  EXPECT_EQ(again.load(), 100);
}

TEST(ThreadTeam, a_loop_does_not_wait_for_the_share_of_a_thread_that_is_not_running) {
  // Two threads; the worker's first block stands for a thread that lost its core: it takes 200 ms.
  // The caller waits (up to 2 s) for the worker to start that block, then must run the rest of the
  // worker's share itself instead of waiting for it: all blocks but the one slow block.
  parallel::ScopedThreads st(2);
  const std::size_t n = 64;
  std::vector<std::thread::id> who(n);
  const auto caller = std::this_thread::get_id();
  std::atomic<bool> worker_started{false};
  parallel::for_each_block(n, [&](std::size_t b) {
    who[b] = std::this_thread::get_id();
    if (who[b] != caller) {
      if (!worker_started.exchange(true)) std::this_thread::sleep_for(std::chrono::milliseconds(200));
      return;
    }
    const auto t0 = std::chrono::steady_clock::now();
    while (!worker_started && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(2))
      std::this_thread::yield();
  });
  if (!worker_started) GTEST_SKIP() << "the worker did not start within 2 s (machine too busy)";
  std::size_t by_caller = 0;
  for (auto id : who) by_caller += id == caller;
  EXPECT_EQ(by_caller, n - 1);  // without stealing: 32, its own share
}

TEST(ThreadTeam, default_team_size_follows_FLEXDEM_THREADS_then_OMP_NUM_THREADS) {
  // Saved and restored, so that the rest of the suite sees the environment it was started with.
  auto saved = [](const char* k) -> std::optional<std::string> {
    const char* v = std::getenv(k);
    return v ? std::optional<std::string>(v) : std::nullopt;
  };
  const auto f = saved("FLEXDEM_THREADS"), o = saved("OMP_NUM_THREADS");
  ::unsetenv("FLEXDEM_THREADS");
  ::unsetenv("OMP_NUM_THREADS");
  EXPECT_GE(parallel::available_cpus(), 1);
  EXPECT_EQ(parallel::default_threads(), parallel::available_cpus());
  ::setenv("OMP_NUM_THREADS", "4,2", 1);  // a nesting list: its first entry
  EXPECT_EQ(parallel::default_threads(), 4);
  ::setenv("FLEXDEM_THREADS", "3", 1);
  EXPECT_EQ(parallel::default_threads(), 3);
  ::setenv("FLEXDEM_THREADS", "zero", 1);  // not a count: ignored
  EXPECT_EQ(parallel::default_threads(), 4);
  ::unsetenv("FLEXDEM_THREADS");
  ::unsetenv("OMP_NUM_THREADS");
  if (f) ::setenv("FLEXDEM_THREADS", f->c_str(), 1);
  if (o) ::setenv("OMP_NUM_THREADS", o->c_str(), 1);
}

}  // namespace
}  // namespace flexdem
