// Which SIMD instruction set deform's dispatched kernels (the batch rotations,
// and with them ARAP's local step and the shape-matching fits) run on in this
// process. Every level's kernels are compiled into every translation unit, so
// the choice depends on the CPU that runs the program, not on -march.
#pragma once

#include "deform/detail/common/simd_level.hpp"

namespace deform {

/// "avx512", "avx2" or "scalar": the highest level this CPU and OS support,
/// chosen once per process at first use and lowered (never raised) by the
/// environment variable DEFORM_SIMD=avx2 or DEFORM_SIMD=scalar. Benches
/// report it as their ISA.
inline const char* simd_isa() noexcept { return detail::simd_level_name(detail::simd_level()); }

/// The highest level this CPU supports, ignoring DEFORM_SIMD.
inline const char* cpu_simd_isa() noexcept { return detail::simd_level_name(detail::detect_simd_level()); }

}  // namespace deform
