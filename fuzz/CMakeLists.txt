# Fuzz targets. Each fuzz_<name>.cpp defines LLVMFuzzerTestOneInput and states
# the invariant it checks. Two ways to build them:
#  - always (with any compiler): replay_<name>, which feeds every file of
#    fuzz/corpus/<name>/ to the target once; registered with ctest, so CI
#    replays the corpora (also under the sanitizer configuration);
#  - with clang and -DDEFORM_FUZZ=ON: real libFuzzer binaries fuzz_<name>
#    (tools/fuzz.sh runs each for a fixed time).
option(DEFORM_FUZZ "Build libFuzzer targets (needs clang)" OFF)

file(GLOB DEFORM_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src IN LISTS DEFORM_FUZZ_SOURCES)
  get_filename_component(target "${src}" NAME_WE)
  string(REGEX REPLACE "^fuzz_" "" name "${target}")
  add_executable(replay_${name} ${src} replay_main.cpp)
  target_link_libraries(replay_${name} PRIVATE deform_dev)
  add_test(NAME fuzz_replay_${name}
    COMMAND replay_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(DEFORM_FUZZ)
    add_executable(${target} ${src})
    target_link_libraries(${target} PRIVATE deform_dev)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  endif()
endforeach()
