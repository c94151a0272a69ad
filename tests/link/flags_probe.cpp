// Built twice: once with -fopenmp -mavx2 -mfma (DEFORM_PROBE = probe_with_flags),
// once with no flags (probe_without_flags).
#include "flags_probe.hpp"

#include "deform/detail/common/blas_threads.hpp"
#include "deform/detail/common/parallel.hpp"
#include "deform/detail/numerics/lane_sums.hpp"

FlagsProbe DEFORM_PROBE() {
  double x[37];
  for (int i = 0; i < 37; ++i) x[i] = 1.0 / (i + 3);
  double sums[deform::detail::kSumLanes] = {};
  // Additions only: -mfma cannot contract them, so both TUs must agree exactly.
  deform::detail::for_each_lane(37, [&](int i, int l) { sums[l] += x[i]; });
#ifdef _OPENMP
  const bool openmp = true;
#else
  const bool openmp = false;
#endif
  return {deform::detail::resolve_threads(true, 0), sizeof(deform::detail::BlasThreads),
          deform::detail::lane_total(sums), openmp};
}
