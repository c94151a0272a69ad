// Compiler attributes the kernels use, empty where the compiler lacks them.
#pragma once

// DEFORM_FLATTEN compiles a loop with its body inlined: left to the inliner,
// a large translation unit can keep the body a call per item
// (docs/performance.md). DEFORM_NOINLINE keeps a cold branch of such a body
// out of the flattened loop.
#if defined(__GNUC__)
#define DEFORM_FLATTEN __attribute__((flatten))
#define DEFORM_NOINLINE __attribute__((noinline))
#else
#define DEFORM_FLATTEN
#define DEFORM_NOINLINE
#endif
