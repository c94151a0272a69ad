// The SIMD level the dispatched kernels run at in this process: chosen once,
// at first use, from what the CPU and the OS support, and lowered (never
// raised) by the DEFORM_SIMD environment variable ("avx512", "avx2",
// "scalar"), so that each path can be measured and tested on one machine.
// The kernels of every level are compiled into every translation unit by
// target attributes (detail/rotation/simd.hpp), so the choice depends on the
// machine that runs the program, never on the flags that built it.
#pragma once

#include <cstdlib>
#include <cstring>

namespace deform::detail {

/// Ordered: a higher level runs on a subset of the machines of a lower one.
enum class SimdLevel : int {
  Scalar = 0,  ///< portable code (SSE2 on x86-64, whatever the compiler emits elsewhere)
  Avx2 = 1,    ///< x86-64 AVX2 + FMA (x86-64-v3)
  Avx512 = 2,  ///< x86-64 AVX-512 F, DQ, VL, BW (x86-64-v4)
};

/// Whether this compiler can build the x86-64 levels' kernels.
#if (defined(__x86_64__) || defined(__i386__)) && (defined(__GNUC__) || defined(__clang__))
#define DEFORM_SIMD_X86 1
#endif

#ifdef DEFORM_SIMD_X86
/// DEFORM_SIMD_BEGIN_AVX2 ... DEFORM_SIMD_END: every function defined in
/// between is compiled for that level, whatever the translation unit's own
/// -march (GCC's target pragma, Clang's attribute pragma).
#if defined(__clang__)
#define DEFORM_SIMD_BEGIN_AVX2 _Pragma("clang attribute push(__attribute__((target(\"avx2,fma\"))), apply_to = function)")
#define DEFORM_SIMD_BEGIN_AVX512 \
  _Pragma("clang attribute push(__attribute__((target(\"avx512f,avx512dq,avx512vl,avx512bw,avx2,fma\"))), apply_to = function)")
#define DEFORM_SIMD_END _Pragma("clang attribute pop")
#else
#define DEFORM_SIMD_BEGIN_AVX2 _Pragma("GCC push_options") _Pragma("GCC target(\"avx2,fma\")")
#define DEFORM_SIMD_BEGIN_AVX512 \
  _Pragma("GCC push_options") _Pragma("GCC target(\"avx512f,avx512dq,avx512vl,avx512bw,avx2,fma\")")
#define DEFORM_SIMD_END _Pragma("GCC pop_options")
#endif
#endif

/// The highest level this CPU and OS run (the compiler's runtime reads
/// CPUID and, for the wide registers, XGETBV).
inline SimdLevel detect_simd_level() noexcept {
#ifdef DEFORM_SIMD_X86
  __builtin_cpu_init();
  const bool v3 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (v3 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
      __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw"))
    return SimdLevel::Avx512;
  if (v3) return SimdLevel::Avx2;
#endif
  return SimdLevel::Scalar;
}

/// The level a DEFORM_SIMD value names; `fallback` when it names none.
inline SimdLevel parse_simd_level(const char* s, SimdLevel fallback) noexcept {
  if (!s) return fallback;
  if (!std::strcmp(s, "avx512")) return SimdLevel::Avx512;
  if (!std::strcmp(s, "avx2")) return SimdLevel::Avx2;
  if (!std::strcmp(s, "scalar")) return SimdLevel::Scalar;
  return fallback;
}

/// The detected level, lowered to DEFORM_SIMD's when that is lower.
inline SimdLevel simd_level_uncached() noexcept {
  const SimdLevel cpu = detect_simd_level();
  const SimdLevel asked = parse_simd_level(std::getenv("DEFORM_SIMD"), cpu);
  return static_cast<int>(asked) < static_cast<int>(cpu) ? asked : cpu;
}

/// simd_level_uncached(), decided once per process.
inline SimdLevel simd_level() noexcept {
  static const SimdLevel level = simd_level_uncached();
  return level;
}

/// "avx512", "avx2" or "scalar".
inline const char* simd_level_name(SimdLevel level) noexcept {
  return level == SimdLevel::Avx512 ? "avx512" : level == SimdLevel::Avx2 ? "avx2" : "scalar";
}

}  // namespace deform::detail
