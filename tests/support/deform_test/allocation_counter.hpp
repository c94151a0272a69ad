// Counts allocations while `counting` is set, for the tests that check that
// a solve or a step allocates nothing: without AddressSanitizer by replacing
// the global operator new and CHOLMOD's allocator (SuiteSparse_config);
// under it (which owns operator new and malloc) through its malloc hook,
// which sees every malloc. Include it in one test file per executable (it
// defines the replacement operators).
#pragma once

#include <catch2/catch.hpp>

#include <SuiteSparse_config.h>

#include <atomic>
#include <cstdlib>
#include <new>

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

