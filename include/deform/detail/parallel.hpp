// Two independent jobs on two OpenMP threads, shared by the ARAP set-up and
// the split CHOLMOD factorization.
#pragma once

#include <exception>

namespace deform::detail {

/// Runs a() and b(), at once on two OpenMP threads when `parallel` (one after
/// the other without OpenMP); an exception from either is rethrown here
/// after both have finished.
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
#ifdef _OPENMP
  if (parallel) {
#pragma omp parallel sections num_threads(2)
    {
#pragma omp section
      run(0);
#pragma omp section
      run(1);
    }
  } else
#endif
  {
    (void)parallel;
    run(0), run(1);
  }
  for (const std::exception_ptr& e : error)
    if (e) std::rethrow_exception(e);
}

}  // namespace deform::detail
