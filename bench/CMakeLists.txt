# Every bench/bench_*.cpp becomes an executable of the same name.
file(GLOB DEFORM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
get_filename_component(_meshes "${PROJECT_SOURCE_DIR}/../shared/meshes" ABSOLUTE)
function(deform_add_bench name src dev)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ${dev})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests/support)
  target_compile_definitions(${name} PRIVATE DEFORM_SHARED_MESHES="${_meshes}")
endfunction()
foreach(src IN LISTS DEFORM_BENCH_SOURCES)
  get_filename_component(name "${src}" NAME_WE)
  deform_add_bench(${name} ${src} deform_dev_compiled)
endforeach()

# The rotation kernels pick their SIMD level at run time (DEFORM_SIMD=avx2
# lowers it); this build measures the rest of the code as a user who builds for
# x86-64-v3 (AVX2 + FMA) gets it, beside the native build. Its CSV gets a suffix.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-march=x86-64-v3 DEFORM_HAS_X86_64_V3)
if(DEFORM_HAS_X86_64_V3)
  deform_add_bench(bench_procrustes_x86_64_v3 ${CMAKE_CURRENT_SOURCE_DIR}/bench_procrustes.cpp deform_dev_base)
  target_compile_options(bench_procrustes_x86_64_v3 PRIVATE -march=x86-64-v3)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12 false positive in Eigen's long double reference (MathFunctions.h),
    # as deform_dev turns off for the native build.
    target_compile_options(bench_procrustes_x86_64_v3 PRIVATE -Wno-maybe-uninitialized)
  endif()
  target_compile_definitions(bench_procrustes_x86_64_v3 PRIVATE DEFORM_BENCH_ISA_TAG="x86-64-v3")
endif()
