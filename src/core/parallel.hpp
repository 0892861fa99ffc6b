#pragma once
// The engine's thread team: fixed work blocks handed out on demand (Box2D v3's solver style).
//
// Why not OpenMP's `parallel for`: its static schedule gives every thread a fixed share of the
// blocks and ends each loop at a barrier where all threads must arrive, spinning. When another
// process takes a core, the descheduled thread holds its share and the others spin waiting for
// it: `flexdem bench engine` went from 582 us/step on 2 threads to 4,800-10,700 us/step with one
// busy process beside it, against 1,070-1,200 us/step on 1 thread (bench/README.md, "Busy
// machine").
//
// Here a loop is a list of blocks whose boundaries the caller fixes, independent of the thread
// count, so results stay bit-identical for any team size (ARCHITECTURE.md, "Determinism"). Each
// thread that is running claims the next block not yet started; the caller claims blocks too and
// returns as soon as every block has finished. A thread that wakes too late finds nothing to do
// and does not hold anyone up. Waiting threads spin only briefly (FLEXDEM_SPIN_US, 1 to 4096 us, default 50)
// and then sleep on a futex, so they give their core to whoever needs it.
//
// The team is a process-wide resource, like OpenMP's thread count: it holds no physics state.
// Its size is set_threads(n), else FLEXDEM_THREADS or OMP_NUM_THREADS, else the CPUs this process
// may run on. Calls from inside a block, or from a second thread while a loop runs, run serially.
#include <cstddef>
#include <type_traits>

namespace flexdem::parallel {

/// Number of threads a loop may use (>= 1), caller included.
int threads();
/// Sets the team size; n <= 0 restores the default. Not to be called from inside a loop.
void set_threads(int n);
/// The default team size: FLEXDEM_THREADS, else OMP_NUM_THREADS, else the usable CPUs.
int default_threads();
/// CPUs this process may run on (its affinity mask).
int available_cpus();
/// Wall-clock seconds from a monotonic clock.
double wall_time_s();

namespace detail {
using BlockFn = void (*)(void* ctx, std::size_t block);
/// Runs fn(ctx, b) for b in [0, n) over the team; returns when all have finished.
void run(std::size_t n, BlockFn fn, void* ctx);
}  // namespace detail

/// Calls f(b) once for every block b in [0, n_blocks), spread over the team. Blocks may run in any
/// order and on any thread: f must write only what belongs to its block.
template <class F>
void for_each_block(std::size_t n_blocks, F&& f) {
  if (n_blocks == 0) return;
  if (n_blocks == 1 || threads() == 1) {
    for (std::size_t b = 0; b < n_blocks; ++b) f(b);
    return;
  }
  using Fn = std::remove_reference_t<F>;
  detail::run(
      n_blocks, [](void* ctx, std::size_t b) { (*static_cast<Fn*>(ctx))(b); },
      const_cast<void*>(static_cast<const void*>(&f)));
}

/// Sets the team size for a scope (tests, benchmarks) and restores the previous one.
class ScopedThreads {
 public:
  explicit ScopedThreads(int n) : saved_(threads()) { set_threads(n); }
  ~ScopedThreads() { set_threads(saved_); }
  ScopedThreads(const ScopedThreads&) = delete;
  ScopedThreads& operator=(const ScopedThreads&) = delete;

 private:
  int saved_;
};

}  // namespace flexdem::parallel
