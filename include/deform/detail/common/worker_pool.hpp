// The one parallel helper set of the library: a process-wide pool of worker
// threads that runs the parts of a job, the caller taking part.
//
// Why not OpenMP's teams: a team's region ends at a barrier that waits for
// every thread of the team, started or not, and libgomp spin-waits there. On
// a machine whose cores are busy (another process, OpenBLAS's own pool
// spinning for its first ~0.1 s after start-up), a thread that the OS has not
// scheduled yet holds the whole region, and a step can take many times one
// thread's time (docs/performance.md has the measurements).
// Here a job is a list of parts that any thread may claim; the caller claims
// parts too and waits only for parts already claimed, so a worker that wakes
// late finds nothing left and the job costs no more than the caller doing it
// alone. Idle workers spin for a fifth of a millisecond (the jobs of one
// iteration find them awake), then sleep on a condition variable.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <memory>
#include <thread>
#include <type_traits>
#include <vector>

#include <unistd.h>

#if (defined(__x86_64__) || defined(__i386__)) && !defined(__GNUC__)
#include <immintrin.h>  // GCC and Clang use the builtin: immintrin.h is slow to parse
#endif

namespace deform::detail {

class WorkerPool {
 public:
  /// The process's pool (created on first use, never destroyed: workers
  /// outlive static destructors harmlessly).
  static WorkerPool& shared() {
    static WorkerPool* pool = new WorkerPool;
    return *pool;
  }

  /// Makes sure threads - 1 workers exist. Allocates: call it from set-up
  /// (compute()), so that jobs in per-iteration loops allocate nothing.
  void reserve(int threads) {
    const int wanted = std::min(threads - 1, kMaxWorkers);
    if (count_.load() >= wanted || inside_part() || getpid() != owner_) return;
    // Not while a job runs (this may be one of its parts): run() then uses
    // the workers there are.
    std::unique_lock<std::mutex> run_lock(run_mutex_, std::try_to_lock);
    if (!run_lock) return;
    while (count_.load() < wanted) {
      const int index = count_.load();
      try {
        std::thread(&WorkerPool::work, this, index).detach();
      } catch (...) {  // no more threads to be had (a process limit): jobs use the workers there are
        return;
      }
      count_.fetch_add(1);
    }
  }

  /// part(p) for each p in [0, parts), each exactly once, on the calling
  /// thread and up to threads - 1 workers; returns when all are done. An
  /// exception from a part is rethrown here after the others finish. Runs
  /// inline when threads or parts is 1, while another job runs (nested or
  /// from another thread), or in a forked child.
  template <class Part>
  void run(int threads, int parts, Part&& part) {
    // Only the trampoline depends on Part: the dispatch below is compiled
    // once, not once per loop body. One thread takes it too, so that each
    // body stays a function of its own rather than being inlined into a
    // large caller, which was slower (docs/performance.md).
    run_parts(threads, parts, [](void* ctx, int p) { (*static_cast<std::remove_reference_t<Part>*>(ctx))(p); },
              const_cast<void*>(static_cast<const void*>(std::addressof(part))));
  }

  /// run() with the part as call(ctx, p).
  void run_parts(int threads, int parts, void (*call)(void*, int), void* ctx) {
    if (parts <= 0) return;
    const int helpers = std::min({threads - 1, parts - 1, static_cast<int>(count_.load())});
    if (helpers <= 0 || parts > kMaxParts || inside_part() || getpid() != owner_ || !run_mutex_.try_lock()) {
      for (int p = 0; p < parts; ++p) call(ctx, p);
      return;
    }
    const auto start = Clock::now();
    if (start < serial_until_) {  // backing off after a stall: the cores are busy
      run_mutex_.unlock();
      for (int p = 0; p < parts; ++p) call(ctx, p);
      return;
    }
    call_ = call;
    ctx_ = ctx;
    error_ = nullptr;
    done_.store(0);
    generation_ = (generation_ + 1) & kGenerationMask;
    state_.store(pack(generation_, helpers, parts, 0));
    if (sleepers_.load() > 0) {
      std::lock_guard<std::mutex> lock(sleep_mutex_);
      wake_.notify_all();
    }
    inside_part() = true;
    for (int p; (p = claim(generation_)) >= 0;) execute(p);
    inside_part() = false;
    const auto all_done = [&] { return done_.load() >= parts; };
    const auto own_done = Clock::now();
    if (!spin_until(all_done)) {
      std::unique_lock<std::mutex> lock(sleep_mutex_);
      caller_waiting_.store(true);
      finished_.wait(lock, all_done);
      caller_waiting_.store(false);
    }
    note_wait(start, own_done, Clock::now());
    std::exception_ptr error = error_;
    run_mutex_.unlock();
    if (error) std::rethrow_exception(error);
  }

 private:
  static constexpr int kMaxWorkers = 255;
  static constexpr int kMaxParts = 65535;
  static constexpr std::uint64_t kGenerationMask = (std::uint64_t(1) << 24) - 1;
  static constexpr std::chrono::microseconds kSpin{200};
  using Clock = std::chrono::steady_clock;

  /// A worker preempted while it holds a part holds up the whole job. When
  /// the caller waited for the last parts more than kStall beyond twice what
  /// its own parts took (a worker that woke late and took its part just
  /// before the caller finished needs about that), the cores are busy with
  /// other work, and jobs run on the caller alone for a while (doubling from
  /// kBackoff up to kMaxBackoff while the stalls go on; a job without one
  /// resets it).
  static constexpr std::chrono::microseconds kStall{300};
  static constexpr std::chrono::milliseconds kBackoff{20}, kMaxBackoff{1000};
  void note_wait(Clock::time_point start, Clock::time_point own_done, Clock::time_point end) {
    const auto waited = end - own_done;
    if (waited > kStall + 2 * (own_done - start)) {
      backoff_ = std::min<Clock::duration>(backoff_ == Clock::duration::zero() ? Clock::duration(kBackoff) : 2 * backoff_,
                                           kMaxBackoff);
      serial_until_ = end + backoff_;
    } else {
      backoff_ = Clock::duration::zero();
    }
  }

  // state_: generation (24 bits) | helpers allowed (8) | parts (16) | next part (16).
  static std::uint64_t pack(std::uint64_t gen, int helpers, int parts, int next) {
    return gen << 40 | std::uint64_t(helpers) << 32 | std::uint64_t(parts) << 16 | std::uint64_t(next);
  }
  static std::uint64_t generation_of(std::uint64_t s) { return s >> 40; }
  static int helpers_of(std::uint64_t s) { return static_cast<int>((s >> 32) & 0xff); }
  static int parts_of(std::uint64_t s) { return static_cast<int>((s >> 16) & 0xffff); }
  static int next_of(std::uint64_t s) { return static_cast<int>(s & 0xffff); }

  WorkerPool() : owner_(getpid()) {}

  /// The next unclaimed part of generation gen, or -1.
  int claim(std::uint64_t gen) {
    std::uint64_t s = state_.load();
    while (generation_of(s) == gen && next_of(s) < parts_of(s))
      if (state_.compare_exchange_weak(s, s + 1)) return next_of(s);
    return -1;
  }

  void execute(int p) {
    try {
      call_(ctx_, p);
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex_);
      if (!error_) error_ = std::current_exception();
    }
    const int parts = parts_of(state_.load());
    if (done_.fetch_add(1) + 1 == parts && caller_waiting_.load()) {
      std::lock_guard<std::mutex> lock(sleep_mutex_);
      finished_.notify_all();
    }
  }

  template <class Ready>
  static bool spin_until(Ready&& ready) {
    const auto until = std::chrono::steady_clock::now() + kSpin;
    for (int k = 1;; ++k) {
      if (ready()) return true;
#if (defined(__x86_64__) || defined(__i386__)) && defined(__GNUC__)
      __builtin_ia32_pause();
#elif defined(__x86_64__) || defined(__i386__)
      _mm_pause();
#endif
      if (k % 64 == 0 && std::chrono::steady_clock::now() > until) return ready();
    }
  }

  /// True on a thread while it runs parts: a job started there runs inline
  /// (run_mutex_ may be this thread's own).
  static bool& inside_part() {
    thread_local bool inside = false;
    return inside;
  }

  void work(int index) {
    inside_part() = true;  // workers only ever run parts
    std::uint64_t seen = generation_of(state_.load());
    for (;;) {
      const auto fresh = [&] { return generation_of(state_.load()) != seen; };
      if (!spin_until(fresh)) {
        std::unique_lock<std::mutex> lock(sleep_mutex_);
        sleepers_.fetch_add(1);
        wake_.wait(lock, fresh);
        sleepers_.fetch_sub(1);
      }
      const std::uint64_t s = state_.load();
      seen = generation_of(s);
      if (index >= helpers_of(s)) continue;  // the job asked for fewer threads
      for (int p; (p = claim(seen)) >= 0;) execute(p);
    }
  }

  const pid_t owner_;
  std::mutex run_mutex_;  // held by the caller of the running job
  std::atomic<std::uint64_t> state_{0};
  std::uint64_t generation_ = 0;  // the running job's (written by its caller only)
  std::atomic<int> count_{0};     // workers started
  std::atomic<int> done_{0};      // parts of the running job finished
  std::atomic<int> sleepers_{0};
  std::atomic<bool> caller_waiting_{false};
  void (*call_)(void*, int) = nullptr;
  void* ctx_ = nullptr;
  std::mutex sleep_mutex_, error_mutex_;
  std::condition_variable wake_, finished_;
  std::exception_ptr error_;
  Clock::time_point serial_until_{};       // jobs run inline until then (written under run_mutex_)
  Clock::duration backoff_ = Clock::duration::zero();
};

/// Parts [0, parts) of a job on up to `threads` threads (see WorkerPool).
template <class Part>
void parallel_parts(int threads, int parts, Part&& part) {
  WorkerPool::shared().run(threads, parts, part);
}

/// Makes sure jobs on `threads` threads need no allocation.
inline void reserve_threads(int threads) { WorkerPool::shared().reserve(threads); }

}  // namespace deform::detail
