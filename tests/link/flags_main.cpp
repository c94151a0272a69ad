// Two translation units, one built with -fopenmp -mavx2 -mfma and one with no
// flags, see the same thread count, the same BlasThreads and the same sums:
// no layout or meaning of the library's threads depends on those flags.
#include <cstdio>

#include "flags_probe.hpp"

int main() {
  const FlagsProbe a = probe_with_flags(), b = probe_without_flags();
  int failures = 0;
  auto check = [&](bool ok, const char* what) {
    if (!ok) std::printf("FAILED: %s\n", what), ++failures;
  };
  check(a.openmp && !b.openmp, "the two TUs were built one with -fopenmp, one without");
  check(a.default_threads == b.default_threads, "threads = 0 gives one count");
  check(a.default_threads >= 1, "the count is at least 1");
  check(a.blas_size == b.blas_size, "BlasThreads has one size");
  check(a.lane_sum == b.lane_sum, "lane sums add in one order: the same bits");
  std::printf("threads %d / %d, BlasThreads %zu / %zu bytes, sum %.17g / %.17g\n", a.default_threads,
              b.default_threads, a.blas_size, b.blas_size, a.lane_sum, b.lane_sum);
  return failures == 0 ? 0 : 1;
}
