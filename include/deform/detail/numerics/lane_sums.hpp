// Sums over a loop kept in a fixed number of interleaved partial sums, so
// that the compiler vectorizes them without reassociating: the result is the
// same order of additions with any flags (-fopenmp or not, any -march), and
// a vector unit of 2, 4 or 8 doubles runs the lanes side by side.
#pragma once

namespace deform::detail {

/// Partial sums per accumulated quantity.
constexpr int kSumLanes = 4;

/// body(i, lane) for i in [0, n): item i adds into partial sum lane
/// i % kSumLanes (the tail continues the same rule).
template <class Body>
inline void for_each_lane(int n, Body&& body) {
  int i = 0;
  for (; i + kSumLanes <= n; i += kSumLanes)
    for (int l = 0; l < kSumLanes; ++l) body(i + l, l);
  for (int l = 0; i < n; ++i, ++l) body(i, l);
}

/// The partial sums combined pairwise, in a fixed order.
inline double lane_total(const double (&v)[kSumLanes]) { return (v[0] + v[1]) + (v[2] + v[3]); }

}  // namespace deform::detail
