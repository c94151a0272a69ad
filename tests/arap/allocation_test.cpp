// ARAP: after compute(), a solve allocates its result's histories and
// nothing else, iterations included. The counter sees every allocation:
// without AddressSanitizer by replacing the global operator new and
// CHOLMOD's allocator (SuiteSparse_config); under it (which owns operator
// new and malloc) through its malloc hook.
#include <catch2/catch.hpp>

#include <SuiteSparse_config.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "arap/arap_fixtures.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define DEFORM_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DEFORM_TEST_ASAN 1
#endif
#endif

namespace {

std::atomic<bool> counting{false};
std::atomic<long> allocations{0};

void note_allocation() {
  if (!counting.load(std::memory_order_relaxed)) return;
  allocations.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace

#ifdef DEFORM_TEST_ASAN

extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*)(const volatile void*, std::size_t),
                                                         void (*)(const volatile void*));

namespace {

void on_malloc(const volatile void*, std::size_t) { note_allocation(); }
void on_free(const volatile void*) {}
const int hooks_installed = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);

/// The sanitizer's hook already sees CHOLMOD's mallocs.
struct CountCholmodAllocations {
  CountCholmodAllocations() { REQUIRE(hooks_installed != 0); }
};

}  // namespace

#else

namespace {

void* counted_malloc(std::size_t n) {
  note_allocation();
  return std::malloc(n);
}
void* counted_calloc(std::size_t n, std::size_t size) {
  note_allocation();
  return std::calloc(n, size);
}
void* counted_realloc(void* p, std::size_t n) {
  note_allocation();
  return std::realloc(p, n);
}

/// CHOLMOD allocates through SuiteSparse_config: count there too while alive.
struct CountCholmodAllocations {
  decltype(SuiteSparse_config.malloc_func) m = SuiteSparse_config.malloc_func;
  decltype(SuiteSparse_config.calloc_func) c = SuiteSparse_config.calloc_func;
  decltype(SuiteSparse_config.realloc_func) r = SuiteSparse_config.realloc_func;
  CountCholmodAllocations() {
    SuiteSparse_config.malloc_func = counted_malloc;
    SuiteSparse_config.calloc_func = counted_calloc;
    SuiteSparse_config.realloc_func = counted_realloc;
  }
  ~CountCholmodAllocations() {
    SuiteSparse_config.malloc_func = m;
    SuiteSparse_config.calloc_func = c;
    SuiteSparse_config.realloc_func = r;
  }
};

}  // namespace

// The replacements below pair malloc with free. GCC 12 still warns when it
// inlines a library vector's operator delete next to the replaced operator
// new (-Wmismatched-new-delete): a false positive for replaced operators.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

void* operator new(std::size_t n) {
  note_allocation();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  note_allocation();
  const std::size_t align = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(align, (n + align - 1) / align * align)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

#endif

namespace {

/// Allocations per solve, after compute(): two solves in a row, then one
/// after a handle change (a row update of the factor), with o's
/// acceleration and threading.
template <class Scalar>
std::vector<long> allocations_per_solve(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::vector<int>& h,
                                        const Eigen::MatrixXd& P, int extra_handle, deform::ArapOptions o) {
  using MatX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  o.max_iterations = 12;
  o.tolerance = 0;
  o.displacement_tolerance = 0;
  deform::ArapSolver<Scalar, 3> solver;
  REQUIRE(solver.compute(V.cast<Scalar>(), F, h, o).info().ok());
  REQUIRE(solver.is_supernodal() == (o.cholmod_mode == deform::CholmodMode::Supernodal));
  REQUIRE(solver.split_factor() == o.parallel);
  const CountCholmodAllocations cholmod_counter;
  std::vector<long> counts;
  auto counted_solve = [&](const MatX& targets) {
    MatX U = V.cast<Scalar>();
    allocations.store(0);
    counting.store(true);
    const deform::ArapResult r = solver.solve(targets, U);
    counting.store(false);
    REQUIRE(r.status.ok());
    REQUIRE(r.iterations == o.max_iterations);
    counts.push_back(allocations.load());
  };
  counted_solve(P.cast<Scalar>());
  counted_solve((0.7 * P).cast<Scalar>());
  std::vector<int> h2 = h;
  h2.push_back(extra_handle);
  Eigen::MatrixXd P2(P.rows() + 1, 3);
  P2 << P, V.row(extra_handle) + Eigen::RowVector3d(0, 0, 0.2);
  REQUIRE(solver.update_handles(h2).info().ok());
  REQUIRE(solver.row_updates() == 1);
  counted_solve(P2.cast<Scalar>());
  return counts;
}

}  // namespace

#ifdef DEFORM_TEST_ASAN
// The sanitizer's hook also sees BLAS's own allocations, and OpenBLAS's
// small-matrix dgemm (SkylakeX) allocates in each call that CHOLMOD's
// supernodal solve makes: that set-up is checked in the normal build, whose
// counter sees deform's and CHOLMOD's allocations. (The other set-ups call
// no BLAS.)
constexpr int kSetups = 2;
#else
constexpr int kSetups = 3;
#endif

TEST_CASE("ARAP: solves allocate only their result with every acceleration and threading in float and double") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  // Above 4096 vertices: the threaded local step and the split factor engage.
  deform::mesh::make_grid(120, 40, 3.0, 1.0, V, F, {0.05, 0.1, 7});
  const std::vector<int> h = arap_test::ends(V, 1e-9, 3.0 - 1e-9);
  const Eigen::MatrixXd P = arap_test::targets(V, h, 1e-9, 0.6, 0.9, 3.0);
  const int extra = 20 * 121 + 60;  // the middle of the grid (121 vertices a row)
  REQUIRE(std::find(h.begin(), h.end(), extra) == h.end());
  for (const auto acceleration :
       {deform::ArapAcceleration::None, deform::ArapAcceleration::Anderson, deform::ArapAcceleration::Lbfgs,
        deform::ArapAcceleration::Nesterov})
    for (int setup = 0; setup < kSetups; ++setup) {  // one thread; two (the split factor); one, supernodal
      deform::ArapOptions o;
      o.acceleration = acceleration;
      o.parallel = setup == 1;
      o.threads = setup == 1 ? 2 : 1;
      if (setup == 2) o.cholmod_mode = deform::CholmodMode::Supernodal;
      INFO("acceleration " << static_cast<int>(acceleration) << ", set-up " << setup);
      // Each solve allocates its ArapResult's two histories, nothing else:
      // not in its set-up, not in any iteration.
      const std::vector<long> expected = {2, 2, 2};
      CHECK(allocations_per_solve<double>(V, F, h, P, extra, o) == expected);
      CHECK(allocations_per_solve<float>(V, F, h, P, extra, o) == expected);
    }
}

TEST_CASE("ARAP allocation counter: counts what it should") {
  // The counter itself must see both kinds of allocation, or the test above proves nothing.
  const CountCholmodAllocations cholmod_counter;
  allocations.store(0);
  counting.store(true);
  std::vector<double>* v = new std::vector<double>(100);
  void* p = SuiteSparse_malloc(10, sizeof(double));
  counting.store(false);
  delete v;
  SuiteSparse_free(p);
  CHECK(allocations.load() == 3);  // the vector object, its buffer, CHOLMOD's block
}
