// BlasThreads: holds OpenBLAS to the calling thread while the library's own
// threads run CHOLMOD's work (the split factor), and restores it after.
#pragma once

#include <mutex>

#include <dlfcn.h>

namespace deform {
namespace detail {

/// OpenBLAS's thread controls, when OpenBLAS is loaded, and the OpenMP
/// runtime's, when one is loaded (OpenBLAS's OpenMP build brings it); null
/// otherwise. Found with dlsym once per process rather than declared, so
/// that no declaration of the caller's (omp.h, cblas.h) meets one of ours,
/// and every translation unit, with -fopenmp or without, sees one class.
/// The libraries are looked up by name as well as in the global scope: a
/// Python module loads CHOLMOD, and so OpenBLAS, with RTLD_LOCAL.
struct BlasControls {
  int (*get_parallel)() = nullptr;      // openblas_get_parallel: 0 sequential, 1 pthreads, 2 OpenMP
  int (*get_num_threads)() = nullptr;   // openblas_get_num_threads
  void (*set_num_threads)(int) = nullptr;
  int (*omp_get_max_threads)() = nullptr;
  void (*omp_set_num_threads)(int) = nullptr;

  static const BlasControls& get() {
    static const BlasControls controls = find();
    return controls;
  }

 private:
  static void* symbol(const char* library, const char* name) {
    if (void* p = dlsym(RTLD_DEFAULT, name)) return p;
    void* handle = dlopen(library, RTLD_LAZY | RTLD_NOLOAD);  // only if already loaded
    if (!handle) return nullptr;
    void* p = dlsym(handle, name);
    dlclose(handle);  // drops the reference RTLD_NOLOAD took; the library stays loaded
    return p;
  }
  template <class F>
  static void find_into(F& f, const char* library, const char* name) {
    f = reinterpret_cast<F>(symbol(library, name));
  }
  static BlasControls find() {
    BlasControls c;
    find_into(c.get_parallel, "libopenblas.so.0", "openblas_get_parallel");
    find_into(c.get_num_threads, "libopenblas.so.0", "openblas_get_num_threads");
    find_into(c.set_num_threads, "libopenblas.so.0", "openblas_set_num_threads");
    find_into(c.omp_get_max_threads, "libgomp.so.1", "omp_get_max_threads");
    find_into(c.omp_set_num_threads, "libgomp.so.1", "omp_set_num_threads");
    if (!c.get_parallel || !c.get_num_threads || !c.set_num_threads) c = BlasControls();
    return c;
  }
};

/// While alive, OpenBLAS runs BLAS on the calling thread, and its thread
/// count is restored after: for the pthreads build when the last BlasThreads
/// of the process ends (two threads that solve at once hold it together),
/// for the OpenMP build per thread. The library's threads parallelize CHOLMOD's work
/// (the split factor); BLAS's own threads would spin against them and
/// anything else on the cores (docs/performance.md): the pthreads build's
/// pool for about 0.1 s after each threaded call, the OpenMP build's teams
/// at their barriers. The pthreads build is set with
/// openblas_set_num_threads; the OpenMP build follows the calling thread's
/// OpenMP thread count, set with omp_set_num_threads.
class BlasThreads {
 public:
  BlasThreads() : c_(BlasControls::get()) {
    if (!c_.get_parallel) return;
    const int build = c_.get_parallel();
    if (build == 1) {  // the count is process-wide: the first holder saves it, the last restores it
      Shared& h = shared();
      const std::lock_guard<std::mutex> lock(h.mutex);
      if (h.holders++ == 0) {
        h.saved = c_.get_num_threads();
        if (h.saved > 1) c_.set_num_threads(1);
      }
      held_ = true;
    }
    if (build == 2 && c_.omp_get_max_threads && c_.omp_set_num_threads) {  // per thread: the caller's own ICV
      const int now = c_.omp_get_max_threads();
      if (now > 1) {
        saved_omp_ = now;
        saved_blas_ = c_.get_num_threads();  // some versions lower their own count to follow
        c_.omp_set_num_threads(1);
      }
    }
  }
  ~BlasThreads() {
    if (held_) {
      Shared& h = shared();
      const std::lock_guard<std::mutex> lock(h.mutex);
      if (--h.holders == 0 && h.saved > 1 && c_.get_num_threads() != h.saved) c_.set_num_threads(h.saved);
    }
    if (saved_omp_ > 0) {
      if (c_.get_num_threads() != saved_blas_) c_.set_num_threads(saved_blas_);
      c_.omp_set_num_threads(saved_omp_);
    }
  }
  BlasThreads(const BlasThreads&) = delete;
  BlasThreads& operator=(const BlasThreads&) = delete;

 private:
  struct Shared {
    std::mutex mutex;
    int holders = 0;  // BlasThreads alive in the process (pthreads build)
    int saved = 0;    // the count before the first of them
  };
  static Shared& shared() {
    static Shared s;
    return s;
  }
  const BlasControls& c_;
  bool held_ = false;  // pthreads build: counted in shared().holders
  int saved_omp_ = 0;   // OpenMP build: the calling thread's OpenMP count before
  int saved_blas_ = 0;  // OpenMP build: OpenBLAS's count before
};

}  // namespace detail
}  // namespace deform
