// The worker pool runs each part of a job exactly once, on any thread,
// returns only when all are done, passes exceptions on, and runs nested or
// concurrent jobs inline instead of deadlocking.
#include <catch2/catch.hpp>

#include <deform/detail/common/parallel.hpp>

#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

using deform::detail::parallel_parts;
using deform::detail::reserve_threads;

TEST_CASE("WorkerPool: every part runs exactly once, whatever the thread and part counts") {
  reserve_threads(4);
  for (int threads = 1; threads <= 4; ++threads)
    for (int parts : {1, 2, 3, 7, 64, 1000}) {
      std::vector<std::atomic<int>> hits(static_cast<std::size_t>(parts));
      for (int job = 0; job < 20; ++job) parallel_parts(threads, parts, [&](int p) { hits[p].fetch_add(1); });
      for (int p = 0; p < parts; ++p) CHECK(hits[p].load() == 20);
    }
}

TEST_CASE("WorkerPool: a part's exception reaches the caller after the other parts finished") {
  reserve_threads(2);
  std::atomic<int> finished{0};
  CHECK_THROWS_AS(parallel_parts(2, 8,
                                 [&](int p) {
                                   if (p == 3) throw std::runtime_error("part 3");
                                   finished.fetch_add(1);
                                 }),
                  std::runtime_error);
  CHECK(finished.load() == 7);
  // The pool is usable afterwards.
  std::atomic<int> again{0};
  parallel_parts(2, 8, [&](int) { again.fetch_add(1); });
  CHECK(again.load() == 8);
}

TEST_CASE("WorkerPool: a job started from a part, or from a second thread at once, runs inline") {
  reserve_threads(2);
  std::atomic<int> inner{0};
  parallel_parts(2, 4, [&](int) { parallel_parts(2, 5, [&](int) { inner.fetch_add(1); }); });
  CHECK(inner.load() == 20);
  std::atomic<int> total{0};
  auto many = [&] {
    for (int job = 0; job < 200; ++job) parallel_parts(2, 6, [&](int) { total.fetch_add(1); });
  };
  std::thread other(many);
  many();
  other.join();
  CHECK(total.load() == 2 * 200 * 6);
}

TEST_CASE("parallel_for and parallel_chunks cover every index once and split only past the grain") {
  reserve_threads(2);
  for (int n : {0, 1, 100, 8191, 16384, 100003}) {
    std::vector<int> seen(static_cast<std::size_t>(n), 0);
    deform::detail::parallel_for(n, 2, [&](int i) { ++seen[i]; });
    for (int i = 0; i < n; ++i) REQUIRE(seen[i] == 1);
    std::vector<int> chunk_seen(static_cast<std::size_t>(n), 0);
    std::atomic<int> chunks{0};
    deform::detail::parallel_chunks(n, 2, [&](int b, int e) {
      chunks.fetch_add(1);
      for (int i = b; i < e; ++i) ++chunk_seen[i];
    });
    for (int i = 0; i < n; ++i) REQUIRE(chunk_seen[i] == 1);
    CHECK(chunks.load() == (n == 0 ? 0 : n >= 2 * deform::detail::kCostlyItems ? 2 : 1));
  }
  CHECK(deform::detail::part_count(100, 2, deform::detail::kCheapItems) == 1);
  CHECK(deform::detail::part_count(2 * deform::detail::kCheapItems, 2, deform::detail::kCheapItems) == 2);
}
