// What two translation units built with different flags see of the library's
// flag-independent parts (tests/CMakeLists.txt builds flags_probe.cpp twice).
#pragma once

#include <cstddef>

struct FlagsProbe {
  int default_threads;      // threads = 0
  std::size_t blas_size;    // sizeof(detail::BlasThreads)
  double lane_sum;          // a for_each_lane sum over fixed data
  bool openmp;              // whether this TU was built with -fopenmp
  unsigned long long rotations_hash;  // the bits of a batch of closest rotations
  const char* isa;          // deform::simd_isa()
};

FlagsProbe probe_with_flags();
FlagsProbe probe_without_flags();
