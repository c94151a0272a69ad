// detail/common/parallel.hpp: the one thread-count rule of ArapOptions and
// ShapeMatchingOptions (parallel, threads), and the reductions over rows
// that give the same bits for every thread count.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "deform/detail/common/parallel.hpp"

TEST_CASE("parallel = false is one thread whatever threads says, else threads with 0 the default", "[parallel]") {
  CHECK(deform::detail::resolve_threads(false, 0) == 1);
  CHECK(deform::detail::resolve_threads(false, 8) == 1);
  CHECK(deform::detail::resolve_threads(true, 3) == 3);
  CHECK(deform::detail::resolve_threads(true, 0) == deform::detail::default_thread_count());
  CHECK(deform::detail::resolve_threads(true, 0) >= 1);
}

TEST_CASE("ordered_sum gives the same bits for every thread count and the sum to rounding", "[parallel]") {
  deform::detail::reserve_threads(8);  // else the pool runs every part on this thread
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const int n : {0, 1, 4095, 4096, 4097, 50000}) {
    INFO("rows " << n);
    std::vector<double> v(static_cast<std::size_t>(n));
    for (double& x : v) x = u(rng) * std::pow(10.0, 6 * u(rng));  // magnitudes over 12 decades
    std::vector<double> partial(static_cast<std::size_t>(deform::detail::sum_chunks(n)));
    auto row = [&](int i) { return v[static_cast<std::size_t>(i)]; };
    const double one = deform::detail::ordered_sum(n, 1, partial.data(), row);
    double plain = 0, magnitude = 0;
    for (const double x : v) plain += x, magnitude += std::abs(x);
    CHECK(std::abs(one - plain) <= 1e-13 * magnitude);
    for (const int threads : {2, 3, 8}) CHECK(deform::detail::ordered_sum(n, threads, partial.data(), row) == one);
  }
}

TEST_CASE("max_over is the largest row for every thread count and passes over NaN like std::max", "[parallel]") {
  deform::detail::reserve_threads(8);
  const int n = 20000;
  std::vector<double> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) v[static_cast<std::size_t>(i)] = std::abs(std::sin(0.37 * i));
  v[12345] = 3.5;
  v[777] = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> partial(static_cast<std::size_t>(deform::detail::sum_chunks(n)));
  for (const int threads : {1, 2, 5}) {
    INFO("threads " << threads);
    CHECK(deform::detail::max_over(n, threads, partial.data(), [&](int i) { return v[static_cast<std::size_t>(i)]; }) == 3.5);
  }
  CHECK(deform::detail::max_over(0, 2, partial.data(), [&](int) { return 1.0; }) == 0.0);
}
