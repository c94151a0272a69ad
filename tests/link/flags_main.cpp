// Two translation units, one built with -fopenmp -mavx2 -mfma and one with no
// flags, see the same thread count, the same BlasThreads, the same sums and
// the same closest rotations to the bit: no layout or meaning of the
// library's threads, reductions or SIMD kernels depends on those flags.
#include <cstdio>
#include <cstring>

#include "flags_probe.hpp"

int main() {
  if (!__builtin_cpu_supports("avx2") || !__builtin_cpu_supports("fma")) {
    std::printf("skipped: one translation unit is built with -mavx2 -mfma, which this CPU cannot run\n");
    return 0;
  }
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
  // The scalar level (DEFORM_SIMD=scalar) is each TU's own code, which -mfma may contract.
  if (std::strcmp(a.isa, "scalar") != 0)
    check(a.rotations_hash == b.rotations_hash, "the batch rotations run the same dispatched kernels: the same bits");
  check(std::strcmp(a.isa, b.isa) == 0, "one SIMD level in the process");
  std::printf("threads %d / %d, BlasThreads %zu / %zu bytes, sum %.17g / %.17g, rotations %llx / %llx on %s\n",
              a.default_threads, b.default_threads, a.blas_size, b.blas_size, a.lane_sum, b.lane_sum,
              a.rotations_hash, b.rotations_hash, a.isa);
  return failures == 0 ? 0 : 1;
}
