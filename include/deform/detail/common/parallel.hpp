// Parallel helpers shared by every module: the thread-count rule and the
// loops that split work over the WorkerPool (detail/common/worker_pool.hpp).
#pragma once

#include <algorithm>
#include <exception>

#include "deform/detail/common/compiler.hpp"
#include "deform/detail/common/thread_count.hpp"
#include "deform/detail/common/worker_pool.hpp"

namespace deform::detail {

/// Threads for an option's value: n > 0 is n; 0 is default_thread_count()
/// (DEFORM_NUM_THREADS, OMP_NUM_THREADS, else the CPUs this process may use).
inline int resolve_threads(int requested) { return requested > 0 ? requested : default_thread_count(); }
/// The one thread-count rule of the options structs: `parallel` false is one
/// thread, else resolve_threads(requested).
inline int resolve_threads(bool parallel, int requested) { return parallel ? resolve_threads(requested) : 1; }

/// Items a part must hold before a loop splits: a job costs a few
/// microseconds to hand out, so a part should take longer than that.
/// kCheapItems: a few arithmetic operations an item (a particle update);
/// kCostlyItems: a 3x3 fit or a cluster's sums.
constexpr int kCheapItems = 8192;
constexpr int kCostlyItems = 512;

/// Parts of [0, n) for `threads` threads, each at least `grain` items.
inline int part_count(long n, int threads, long grain) {
  if (threads <= 1 || n < 2 * grain) return 1;
  return static_cast<int>(std::min<long>(threads, n / grain));
}

/// Item range [begin, end) of part p of `parts` over [0, n).
inline long part_begin(long n, int p, int parts) { return static_cast<long>(static_cast<long double>(n) * p / parts); }

/// for (i = 0; i < n; ++i) body(i), in contiguous parts.
template <class Body>
void parallel_for(int n, int threads, Body&& body, int grain = kCheapItems) {
  const int parts = part_count(n, threads, grain);
  parallel_parts(threads, parts, [&](int p) DEFORM_FLATTEN {
    const int b = static_cast<int>(part_begin(n, p, parts)), e = static_cast<int>(part_begin(n, p + 1, parts));
    for (int i = b; i < e; ++i) body(i);
  });
}

/// body(begin, end) over contiguous parts of [0, n) (batch kernels that take
/// a pointer range).
template <class Body>
void parallel_chunks(int n, int threads, Body&& body, int grain = kCostlyItems) {
  if (n <= 0) return;
  const int parts = part_count(n, threads, grain);
  parallel_parts(threads, parts, [&](int p) {
    const int b = static_cast<int>(part_begin(n, p, parts)), e = static_cast<int>(part_begin(n, p + 1, parts));
    if (e > b) body(b, e);
  });
}

/// Rows of one partial sum in ordered_sum(): fixed, so that a sum is the
/// same bits for every thread count.
constexpr int kSumChunk = 4096;
/// The partial sums ordered_sum() needs for n rows.
inline int sum_chunks(int n) { return (n + kSumChunk - 1) / kSumChunk; }

/// combine(...combine(combine(identity, row(0)), row(1))..., row(n - 1)) in
/// chunks of kSumChunk rows, each combined in order from `identity`, then
/// the chunks' results in order. partial: sum_chunks(n) values of scratch.
/// row(i) may also update row i.
template <class Row, class Combine>
double reduce_chunks(int n, int threads, double* partial, double identity, Row&& row, Combine&& combine) {
  const int chunks = sum_chunks(n);
  parallel_for(chunks, threads, [&](int c) {
    const int e = std::min(n, (c + 1) * kSumChunk);
    double acc = identity;
    for (int i = c * kSumChunk; i < e; ++i) acc = combine(acc, double(row(i)));
    partial[c] = acc;
  }, std::max(1, kCheapItems / kSumChunk));
  double acc = identity;
  for (int c = 0; c < chunks; ++c) acc = combine(acc, partial[c]);
  return acc;
}

/// sum of row(i) over [0, n), in the fixed chunks of reduce_chunks().
template <class Row>
double ordered_sum(int n, int threads, double* partial, Row&& row) {
  return reduce_chunks(n, threads, partial, 0.0, row, [](double a, double b) { return a + b; });
}

/// The largest of 0 and every row(i) over [0, n) (a NaN row is passed over,
/// as std::max passes it).
template <class Row>
double max_over(int n, int threads, double* partial, Row&& row) {
  return reduce_chunks(n, threads, partial, 0.0, row, [](double a, double b) { return std::max(a, b); });
}

/// Runs a() and b(), at once on two threads when `parallel`, else one after
/// the other; an exception from either is rethrown after both finished.
template <class A, class B>
void run_both(bool parallel, A&& a, B&& b) {
  std::exception_ptr error[2];
  auto run = [&](int which) {
    try {
      which == 0 ? a() : b();
    } catch (...) {
      error[which] = std::current_exception();
    }
  };
  parallel_parts(parallel ? 2 : 1, 2, run);
  for (const std::exception_ptr& e : error)
    if (e) std::rethrow_exception(e);
}

}  // namespace deform::detail
