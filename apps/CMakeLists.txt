# Command-line programs built on the library.
add_executable(deform-arap deform_arap.cpp)
target_link_libraries(deform-arap PRIVATE deform_dev)

if(DEFORM_BUILD_TESTS)
  set(_cli $<TARGET_FILE:deform-arap>)
  set(_work ${CMAKE_CURRENT_BINARY_DIR}/cli_test)
  file(MAKE_DIRECTORY ${_work})
  add_test(NAME cli_arap_help COMMAND deform-arap --help)
  add_test(NAME cli_arap_bends_strip
    COMMAND deform-arap ${CMAKE_CURRENT_SOURCE_DIR}/testdata/strip.obj --fix "x<0.05"
            --move "x>0.95" --by 0,0.3,0 --rotate 1,0,0,30 --iterations 20 -o ${_work}/strip_out.obj)
  # Progress lines on (as on a terminal), so the per-iteration hook runs too.
  set_tests_properties(cli_arap_bends_strip PROPERTIES ENVIRONMENT DEFORM_PROGRESS=1
    PASS_REGULAR_EXPRESSION "iteration +20 +energy")
  add_test(NAME cli_arap_rejects_bad_selection
    COMMAND deform-arap ${CMAKE_CURRENT_SOURCE_DIR}/testdata/strip.obj --fix "q<3" -o ${_work}/x.obj)
  set_tests_properties(cli_arap_rejects_bad_selection PROPERTIES WILL_FAIL TRUE)
  add_test(NAME cli_arap_rejects_missing_file
    COMMAND deform-arap ${_work}/does_not_exist.obj --fix "x<0.1" --move "x>0.9" -o ${_work}/x.obj)
  set_tests_properties(cli_arap_rejects_missing_file PROPERTIES WILL_FAIL TRUE)
endif()
