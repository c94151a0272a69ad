// Built twice: once with -fopenmp -mavx2 -mfma (DEFORM_PROBE = probe_with_flags),
// once with no flags (probe_without_flags).
#include "flags_probe.hpp"

#include "deform/detail/common/blas_threads.hpp"
#include "deform/detail/common/parallel.hpp"
#include "deform/detail/numerics/lane_sums.hpp"
#include "deform/procrustes.hpp"
#include "deform/simd.hpp"

#include <cstring>
#include <vector>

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
  // 37 matrices: the SIMD groups and the scalar tail, all dispatched at run time
  std::vector<Eigen::Matrix3d> M(37), R(37);
  unsigned long long state = 12345;
  for (Eigen::Matrix3d& m : M)
    for (int k = 0; k < 9; ++k) {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      m.data()[k] = static_cast<double>(state >> 11) * 0x1.0p-53 - 0.5;
    }
  deform::closest_rotations<double, 3>(M.data(), R.data(), M.size());
  unsigned long long hash = 1469598103934665603ull;
  for (const Eigen::Matrix3d& r : R)
    for (int k = 0; k < 9; ++k) {
      unsigned long long bits;
      std::memcpy(&bits, r.data() + k, sizeof bits);
      hash = (hash ^ bits) * 1099511628211ull;
    }
  return {deform::detail::resolve_threads(true, 0), sizeof(deform::detail::BlasThreads),
          deform::detail::lane_total(sums), openmp, hash, deform::simd_isa()};
}
