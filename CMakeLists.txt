cmake_minimum_required(VERSION 3.16)
project(deform VERSION 0.1.0 LANGUAGES CXX)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(DEFORM_TOP_LEVEL ON)
else()
  set(DEFORM_TOP_LEVEL OFF)
endif()

option(DEFORM_BUILD_TESTS "Build deform's tests" ${DEFORM_TOP_LEVEL})
option(DEFORM_BUILD_BENCH "Build deform's benchmarks" ${DEFORM_TOP_LEVEL})
option(DEFORM_BUILD_EXAMPLES "Build deform's examples and tools" ${DEFORM_TOP_LEVEL})
option(DEFORM_SANITIZE "Build tests with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(DEFORM_NATIVE "Compile tests/bench with -march=native (SIMD paths)" ON)

include(GNUInstallDirs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# --- the library: header only ------------------------------------------------
add_library(deform INTERFACE)
add_library(deform::deform ALIAS deform)
target_compile_features(deform INTERFACE cxx_std_17)
target_include_directories(deform INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The worker pool is std::thread; BLAS's thread controls are found with dlsym.
find_package(Threads REQUIRED)
target_link_libraries(deform INTERFACE Eigen3::Eigen Threads::Threads ${CMAKE_DL_LIBS})

# CHOLMOD is optional for the core (OBJ, meshes, Procrustes); ARAP and the
# implicit shape matching need it: link deform::cholmod to get it.
find_package(CHOLMOD)
if(CHOLMOD_FOUND)
  add_library(deform_cholmod INTERFACE)
  add_library(deform::cholmod ALIAS deform_cholmod)
  set_target_properties(deform_cholmod PROPERTIES EXPORT_NAME cholmod)
  target_link_libraries(deform_cholmod INTERFACE deform CHOLMOD::CHOLMOD)
endif()

# --- deform::compiled: the class templates instantiated once ------------------
# Optional. A target that links it compiles with DEFORM_EXTERN_TEMPLATES, so
# its translation units skip the members of ShapeMatching, ShapeMatchingImplicit
# and ArapSolver (float and double, 2D and 3D) and link them from here. Build it
# with the same -march as the code that links it: Eigen's ABI depends on it.
set(DEFORM_COMPILED_SOURCES src/shape_matching_float.cpp src/shape_matching_double.cpp)
if(CHOLMOD_FOUND)
  list(APPEND DEFORM_COMPILED_SOURCES src/shape_matching_implicit_float.cpp src/shape_matching_implicit_double.cpp
    src/arap_float.cpp src/arap_double.cpp)
endif()
list(TRANSFORM DEFORM_COMPILED_SOURCES PREPEND "${CMAKE_CURRENT_SOURCE_DIR}/")
# deform_add_compiled(<name> <libraries>...): the instantiations, built with
# and exporting the given libraries' usage requirements.
function(deform_add_compiled name)
  add_library(${name} STATIC ${DEFORM_COMPILED_SOURCES})
  target_compile_definitions(${name} INTERFACE DEFORM_EXTERN_TEMPLATES)  # its own sources define the members
  target_link_libraries(${name} PUBLIC ${ARGN})
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

option(DEFORM_BUILD_COMPILED "Build and install deform::compiled (instantiated class templates)" ON)
if(DEFORM_BUILD_COMPILED)
  set(_deps deform)
  if(CHOLMOD_FOUND)
    set(_deps deform_cholmod)
  endif()
  deform_add_compiled(deform_compiled ${_deps})
  add_library(deform::compiled ALIAS deform_compiled)
  set_target_properties(deform_compiled PROPERTIES EXPORT_NAME compiled)
  if(NOT DEFORM_TOP_LEVEL)
    # As a subproject it is built only when something links it.
    set_target_properties(deform_compiled PROPERTIES EXCLUDE_FROM_ALL ON)
  endif()
endif()

# --- install + package config ---------------------------------------------------
include(CMakePackageConfigHelpers)
set(DEFORM_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/deform")
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(_deform_targets deform)
if(CHOLMOD_FOUND)
  list(APPEND _deform_targets deform_cholmod)
endif()
if(DEFORM_BUILD_COMPILED AND DEFORM_TOP_LEVEL)
  list(APPEND _deform_targets deform_compiled)
endif()
install(TARGETS ${_deform_targets} EXPORT deformTargets)
install(EXPORT deformTargets NAMESPACE deform:: DESTINATION ${DEFORM_CMAKE_DIR})
configure_package_config_file(cmake/deformConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/deformConfig.cmake"
  INSTALL_DESTINATION ${DEFORM_CMAKE_DIR})
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/deformConfigVersion.cmake"
  COMPATIBILITY SameMajorVersion ARCH_INDEPENDENT)
install(FILES
  "${CMAKE_CURRENT_BINARY_DIR}/deformConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/deformConfigVersion.cmake"
  cmake/FindCHOLMOD.cmake
  DESTINATION ${DEFORM_CMAKE_DIR})

# --- project-internal build settings (never exported) ----------------------------
if(DEFORM_BUILD_TESTS OR DEFORM_BUILD_BENCH OR DEFORM_BUILD_EXAMPLES)
  # deform_dev_base: warnings, CHOLMOD, sanitizers; deform_dev adds
  # -march=native (a bench that measures another ISA links the base only).
  add_library(deform_dev_base INTERFACE)
  target_link_libraries(deform_dev_base INTERFACE deform)
  target_compile_options(deform_dev_base INTERFACE -Wall -Wextra -Wpedantic)
  if(CHOLMOD_FOUND)
    target_link_libraries(deform_dev_base INTERFACE deform_cholmod)
  endif()
  if(DEFORM_SANITIZE)
    target_compile_options(deform_dev_base INTERFACE -fsanitize=address,undefined
      -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
    target_link_options(deform_dev_base INTERFACE -fsanitize=address,undefined)
  endif()
  add_library(deform_dev INTERFACE)
  target_link_libraries(deform_dev INTERFACE deform_dev_base)
  if(DEFORM_NATIVE)
    target_compile_options(deform_dev INTERFACE -march=native)
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      # GCC 12 false positives inside its own AVX-512 intrinsics
      # (_mm256_undefined_pd, and the __Y of _mm512_rsqrt14_pd in
      # avx512fintrin.h) when Eigen vectorizes. The sanitized build, without
      # -march, keeps both warnings on for every line of ours.
      target_compile_options(deform_dev INTERFACE -Wno-maybe-uninitialized -Wno-uninitialized)
    endif()
  endif()
  # The tests, benches and tools link the instantiations built with deform_dev's
  # flags, so each of their translation units compiles only its own code.
  deform_add_compiled(deform_dev_compiled deform_dev)
endif()

if(DEFORM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(fuzz)
endif()
if(DEFORM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(DEFORM_BUILD_EXAMPLES)
  add_subdirectory(examples)
  add_subdirectory(apps)
endif()

# --- API reference (Doxygen): target deform_docs, ctest api_docs_complete --------
include(DeformDocs)
