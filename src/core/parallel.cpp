#include "core/parallel.hpp"

#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace flexdem::parallel {

namespace {

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// A positive count from the environment, 0 when unset. A value that is not a count (or, for
/// OMP_NUM_THREADS, a list starting with one) is ignored with a warning naming it.
int env_int(const char* name) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') return 0;
  char* end = nullptr;
  const long n = std::strtol(v, &end, 10);  // OMP_NUM_THREADS may be a list: take its first entry
  if (end == v || n <= 0 || n > 4096) {
    std::fprintf(stderr, "flexdem: warning: ignoring %s=\"%s\" (expected a count from 1 to 4096)\n",
                 name, v);
    return 0;
  }
  return static_cast<int>(n);
}

/// The team: the caller of a loop plus `workers`. One loop runs at a time.
///
/// A loop's blocks are cut into one contiguous share per thread (thread k: units
/// [n k / T, n (k+1) / T)), the same range in every loop of the same size, so each thread keeps
/// touching the particles its cache already holds, as with a static schedule. A thread runs its own
/// share from the front and then steals units from the back of the others' shares, one at a time:
/// the share of a thread that is not running is done by the others, and at most the unit a
/// descheduled thread has started is waited for.
///
/// A share is one 64-bit word: (epoch << 32) | (front << 16) | back, front and back counted from
/// the share's start. A claim is a compare-and-swap on it, so a thread still on a finished loop
/// (old epoch) can never claim a unit of the next one. The loop's function and context are read
/// only after a successful claim: the loop cannot finish before the claimed unit is reported, so
/// the caller cannot have replaced them. Finished units are reported once per thread and loop.
struct alignas(128) Share {
  std::atomic<std::uint64_t> word{0};
};

constexpr std::uint32_t kMaxUnitsPerShare = 0xffffu;

struct Team {
  std::mutex submit;  // held by the thread running a loop; other callers run serially
  std::vector<std::thread> workers;
  std::unique_ptr<Share[]> shares;  // [workers.size() + 1]; share 0 is the caller's
  std::atomic<int> size{0};  // threads a loop may use, caller included (0: not yet resolved)
  std::int64_t spin_ns = 50'000;

  // Each on its own cache line (two, for the adjacent-line prefetcher): the workers poll `epoch`
  // while completions hit `done`.
  alignas(128) std::atomic<std::uint32_t> epoch{0};  // futex word the idle workers sleep on
  alignas(128) std::atomic<std::uint32_t> done{0};  // units finished; the caller's futex word
  alignas(128) std::atomic<std::uint32_t> sleepers{0};
  std::atomic<std::uint32_t> caller_sleeping{0};
  std::atomic<bool> stop{false};

  // The current loop (valid while it runs).
  detail::BlockFn fn = nullptr;
  void* ctx = nullptr;
  std::size_t n_blocks = 0;
  std::size_t unit = 1;        // blocks per unit (1 unless a share would exceed 65,535 units)
  std::uint32_t n_units = 0;
  std::uint32_t team_size = 1;  // shares in the current loop
  std::exception_ptr error;
  std::mutex error_mutex;

  Team() {
    if (const int us = env_int("FLEXDEM_SPIN_US")) spin_ns = std::int64_t{us} * 1000;
  }
  ~Team() { stop_workers(); }

  void stop_workers() {
    if (workers.empty()) return;
    stop.store(true, std::memory_order_seq_cst);
    epoch.fetch_add(1, std::memory_order_seq_cst);
    epoch.notify_all();
    for (auto& w : workers) w.join();
    workers.clear();
    stop.store(false, std::memory_order_seq_cst);
  }
};

Team& team() {
  static Team t;
  return t;
}

// True on a worker thread and on a caller while its loop runs: nested loops run serially.
thread_local bool in_loop = false;

inline std::uint32_t share_start(std::uint32_t n_units, std::uint32_t k, std::uint32_t T) {
  return static_cast<std::uint32_t>(std::uint64_t{n_units} * k / T);
}

void run_unit(Team& t, std::uint32_t u) {
  const std::size_t b0 = std::size_t{u} * t.unit, b1 = std::min(t.n_blocks, b0 + t.unit);
  try {
    for (std::size_t b = b0; b < b1; ++b) t.fn(t.ctx, b);
  } catch (...) {
    std::lock_guard lk(t.error_mutex);
    if (!t.error) t.error = std::current_exception();
  }
}

/// Thread `me` in loop `e`: its own share from the front, then the others' from the back.
void work(Team& t, std::uint32_t e, std::uint32_t me, std::uint32_t T) {
  std::uint32_t ran = 0;
  for (std::uint32_t q = 0; q < T; ++q) {
    const std::uint32_t k = (me + q) % T;
    std::atomic<std::uint64_t>& w = t.shares[k].word;
    std::uint64_t v = w.load(std::memory_order_acquire);
    for (;;) {
      const auto front = static_cast<std::uint32_t>((v >> 16) & 0xffffu);
      const auto back = static_cast<std::uint32_t>(v & 0xffffu);
      if ((v >> 32) != e || front >= back) break;
      const std::uint64_t next = q == 0 ? v + (std::uint64_t{1} << 16) : v - 1;
      if (!w.compare_exchange_weak(v, next, std::memory_order_acq_rel, std::memory_order_acquire))
        continue;
      run_unit(t, share_start(t.n_units, k, T) + (q == 0 ? front : back - 1));
      ++ran;
      v = w.load(std::memory_order_acquire);
    }
  }
  if (ran == 0) return;
  // The loop is still running here (our units are unreported), so n_units is this loop's.
  const std::uint32_t total = t.n_units;
  if (t.done.fetch_add(ran, std::memory_order_seq_cst) + ran == total &&
      t.caller_sleeping.load(std::memory_order_seq_cst) != 0)
    t.done.notify_one();
}

/// Polls `ready` until it returns true or spin_ns have passed; false if it timed out. The first
/// polls pause the core; later ones yield it, so that on an oversubscribed machine a waiting thread
/// hands its core to a thread that has work (ours or another process's) instead of burning it.
template <class Ready>
bool spin_until(const Team& t, Ready&& ready) {
  const std::int64_t start = now_ns(), deadline = start + t.spin_ns, pause_until = start + 2'000;
  for (unsigned k = 1;; ++k) {
    if (ready()) return true;
    if ((k & 15u) != 0) {
      cpu_relax();
      continue;
    }
    const std::int64_t now = now_ns();
    if (now > deadline) return false;
    if (now > pause_until) sched_yield();
  }
}

/// Waits until `epoch` differs from `seen` (or the team stops): spins up to spin_ns, then sleeps.
std::uint32_t wait_for_loop(Team& t, std::uint32_t seen) {
  std::uint32_t e = seen;
  if (spin_until(t, [&] { return (e = t.epoch.load(std::memory_order_acquire)) != seen; }))
    return e;
  t.sleepers.fetch_add(1, std::memory_order_seq_cst);
  while ((e = t.epoch.load(std::memory_order_seq_cst)) == seen) t.epoch.wait(seen);
  t.sleepers.fetch_sub(1, std::memory_order_seq_cst);
  return e;
}

void worker_main(Team& t, std::uint32_t seen, std::uint32_t me, std::uint32_t T) {
  in_loop = true;
  for (;;) {
    seen = wait_for_loop(t, seen);
    if (t.stop.load(std::memory_order_acquire)) return;
    work(t, seen, me, T);
  }
}

int resolved_size(Team& t) {
  int s = t.size.load(std::memory_order_relaxed);
  if (s != 0) return s;
  const int d = default_threads();
  return t.size.compare_exchange_strong(s, d, std::memory_order_relaxed) ? d : s;
}

void run_serial(std::size_t n, detail::BlockFn fn, void* ctx) {
  for (std::size_t b = 0; b < n; ++b) fn(ctx, b);
}

}  // namespace

int available_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) == 0) {
    const int c = CPU_COUNT(&set);
    if (c > 0) return c;
  }
  const unsigned h = std::thread::hardware_concurrency();
  return h > 0 ? static_cast<int>(h) : 1;
}

int default_threads() {
  if (const int n = env_int("FLEXDEM_THREADS")) return n;
  if (const int n = env_int("OMP_NUM_THREADS")) return n;
  return available_cpus();
}

int threads() { return resolved_size(team()); }

void set_threads(int n) {
  Team& t = team();
  std::lock_guard lk(t.submit);
  const int want = n > 0 ? n : default_threads();
  if (want == resolved_size(t)) return;
  t.stop_workers();
  t.size.store(want, std::memory_order_relaxed);  // workers start at the next loop
}

double wall_time_s() { return static_cast<double>(now_ns()) * 1e-9; }

namespace detail {

void run(std::size_t n, BlockFn fn, void* ctx) {
  if (in_loop) return run_serial(n, fn, ctx);
  Team& t = team();
  std::unique_lock lk(t.submit, std::try_to_lock);
  if (!lk.owns_lock()) return run_serial(n, fn, ctx);
  const int size = resolved_size(t);
  if (size <= 1) return run_serial(n, fn, ctx);
  const auto T = static_cast<std::uint32_t>(size);
  if (t.workers.size() != T - 1) {
    t.stop_workers();
    t.shares = std::make_unique<Share[]>(T);
    const std::uint32_t e0 = t.epoch.load(std::memory_order_seq_cst);
    for (std::uint32_t k = 1; k < T; ++k) t.workers.emplace_back(worker_main, std::ref(t), e0, k, T);
  }

  // Units of `unit` blocks, so that no share holds more than 65,535 of them.
  const std::size_t cap = std::size_t{kMaxUnitsPerShare} * T;
  t.unit = n <= cap ? 1 : (n + cap - 1) / cap;
  t.n_blocks = n;
  t.n_units = static_cast<std::uint32_t>((n + t.unit - 1) / t.unit);
  t.fn = fn, t.ctx = ctx;
  t.error = nullptr;
  t.done.store(0, std::memory_order_relaxed);
  const std::uint32_t e = t.epoch.load(std::memory_order_relaxed) + 1;
  for (std::uint32_t k = 0; k < T; ++k) {
    const std::uint32_t len = share_start(t.n_units, k + 1, T) - share_start(t.n_units, k, T);
    t.shares[k].word.store((std::uint64_t{e} << 32) | len, std::memory_order_relaxed);
  }
  t.epoch.store(e, std::memory_order_seq_cst);  // publishes the loop (release)
  if (t.sleepers.load(std::memory_order_seq_cst) != 0) t.epoch.notify_all();

  in_loop = true;
  work(t, e, 0, T);
  // Every unit is claimed; wait for the ones still running elsewhere.
  const std::uint32_t nu = t.n_units;
  if (!spin_until(t, [&] { return t.done.load(std::memory_order_acquire) == nu; })) {
    t.caller_sleeping.store(1, std::memory_order_seq_cst);
    std::uint32_t d;
    while ((d = t.done.load(std::memory_order_seq_cst)) != nu) t.done.wait(d);
    t.caller_sleeping.store(0, std::memory_order_seq_cst);
  }
  in_loop = false;
  if (t.error) {
    std::exception_ptr err = t.error;
    t.error = nullptr;
    lk.unlock();
    std::rethrow_exception(err);
  }
}

}  // namespace detail

}  // namespace flexdem::parallel
