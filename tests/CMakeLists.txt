find_package(Catch2 2 REQUIRED)
include(Catch)

add_library(deform_catch_main STATIC catch_main.cpp)
# Catch2's own main pulls in std::regex, where GCC 12 with sanitizers reports a
# -Wmaybe-uninitialized false positive inside libstdc++; not our code.
set_source_files_properties(catch_main.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
target_link_libraries(deform_catch_main PUBLIC Catch2::Catch2 deform_dev_compiled)
# tests/support: test inputs shared with the benches (not installed)
target_include_directories(deform_catch_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/support)

# Where the real-world meshes live (../shared/meshes beside the checkout).
# Tests that need them skip with a message when the folder is absent.
get_filename_component(DEFORM_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" ABSOLUTE)
target_compile_definitions(deform_catch_main PUBLIC
  DEFORM_SHARED_DIR="${DEFORM_SHARED_DIR}")

# Every tests/**/<name>_test.cpp becomes the executable test_<dir>_<name>;
# each TEST_CASE is its own ctest entry, so a failure is named by case.
# --warn NoTests fails an entry that matches no case: CTest splits names at
# ';', and such a half-name would otherwise pass without running anything.
file(GLOB_RECURSE DEFORM_TEST_SOURCES CONFIGURE_DEPENDS
  RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src IN LISTS DEFORM_TEST_SOURCES)
  string(REGEX REPLACE "_test\\.cpp$" "" name "${src}")
  string(REPLACE "/" "_" name "test_${name}")
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE deform_catch_main)
  catch_discover_tests(${name} TEST_PREFIX "${name}: " EXTRA_ARGS --warn NoTests
    PROPERTIES SKIP_RETURN_CODE 4)
endforeach()

# Explicit shape matching compiles and links with deform::deform alone, even
# with cholmod.h on the include path (no layout or symbol depends on it).
if(CHOLMOD_FOUND)
  add_executable(link_explicit_shape_matching link/explicit_shape_matching.cpp)
  target_link_libraries(link_explicit_shape_matching PRIVATE deform)
  target_include_directories(link_explicit_shape_matching PRIVATE ${CHOLMOD_INCLUDE_DIR})
  target_compile_options(link_explicit_shape_matching PRIVATE -Wall -Wextra)
  add_test(NAME link_explicit_shape_matching COMMAND link_explicit_shape_matching)
endif()

# Two translation units built with different flags (-fopenmp -mavx2 -mfma and
# none) agree on the thread count, BlasThreads and the lane sums.
find_package(OpenMP)
if(OpenMP_CXX_FOUND AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  add_executable(link_flags_agree link/flags_main.cpp link/flags_probe.cpp link/flags_probe_with_flags.cpp)
  set_source_files_properties(link/flags_probe.cpp PROPERTIES COMPILE_DEFINITIONS DEFORM_PROBE=probe_without_flags)
  set_source_files_properties(link/flags_probe_with_flags.cpp PROPERTIES
    COMPILE_DEFINITIONS DEFORM_PROBE=probe_with_flags COMPILE_OPTIONS "${OpenMP_CXX_FLAGS};-mavx2;-mfma")
  target_link_libraries(link_flags_agree PRIVATE deform)
  target_link_options(link_flags_agree PRIVATE ${OpenMP_CXX_FLAGS})  # libgomp only: one TU compiles with it
  target_compile_options(link_flags_agree PRIVATE -Wall -Wextra)
  add_test(NAME link_flags_agree COMMAND link_flags_agree)
endif()

# find_package(deform) from an installed tree, used by a tiny consumer project.
add_test(NAME install_consumer
  COMMAND ${CMAKE_COMMAND}
    -DDEFORM_SOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DDEFORM_BINARY_DIR=${PROJECT_BINARY_DIR}
    -DCONSUMER_SOURCE_DIR=${PROJECT_SOURCE_DIR}/examples/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work
    -DGENERATOR=${CMAKE_GENERATOR}
    -P ${PROJECT_SOURCE_DIR}/examples/consumer/run_consumer_test.cmake)

# The layout rules of include/ (header length, layering, a test per public header).
add_test(NAME include_layout COMMAND ${CMAKE_COMMAND} -DDEFORM_ROOT=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/layout/check_layout.cmake)
