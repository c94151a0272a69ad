// BlasThreads: holds OpenBLAS to the calling thread while the library's own
// threads run CHOLMOD's work (the split factor), and restores it after.
#pragma once

#ifdef _OPENMP
#include <omp.h>
#endif

// OpenBLAS's thread controls, when OpenBLAS is the BLAS that CHOLMOD loaded
// (weak: null with any other BLAS).
extern "C" {
int openblas_get_parallel(void) __attribute__((weak));
int openblas_get_num_threads(void) __attribute__((weak));
void openblas_set_num_threads(int) __attribute__((weak));
}

namespace deform {
namespace detail {

/// While alive, OpenBLAS runs BLAS on the calling thread, and its thread
/// count is restored after. The library's threads parallelize CHOLMOD's work
/// (the split factor); BLAS's own threads would spin against them and
/// anything else on the cores (docs/performance.md): the pthreads build's
/// pool for about 0.1 s after each threaded call, the OpenMP build's teams
/// at their barriers. The pthreads build is set with
/// openblas_set_num_threads; the OpenMP build follows the calling thread's
/// OpenMP thread count, set with omp_set_num_threads (when this translation
/// unit has OpenMP; else it is left alone).
class BlasThreads {
 public:
  BlasThreads() {
    if (!openblas_get_parallel || !openblas_get_num_threads || !openblas_set_num_threads) return;
    const int build = openblas_get_parallel();  // 0: sequential, 1: pthreads, 2: OpenMP
    if (build == 1) {
      const int now = openblas_get_num_threads();
      if (now > 1) {
        saved_ = now;
        openblas_set_num_threads(1);
      }
    }
#ifdef _OPENMP
    if (build == 2) {
      const int now = omp_get_max_threads();
      if (now > 1) {
        saved_omp_ = now;
        saved_ = openblas_get_num_threads();  // some versions lower their own count to follow
        omp_set_num_threads(1);
      }
    }
#endif
  }
  ~BlasThreads() {
    if (saved_ > 0 && openblas_get_num_threads() != saved_) openblas_set_num_threads(saved_);
#ifdef _OPENMP
    if (saved_omp_ > 0) omp_set_num_threads(saved_omp_);
#endif
  }
  BlasThreads(const BlasThreads&) = delete;
  BlasThreads& operator=(const BlasThreads&) = delete;

 private:
  int saved_ = 0;      // pthreads build: its count before
#ifdef _OPENMP
  int saved_omp_ = 0;  // OpenMP build: the calling thread's OpenMP count before
#endif
};

}  // namespace detail
}  // namespace deform
