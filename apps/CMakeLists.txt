# Command-line programs built on the library.
add_executable(deform-arap deform_arap.cpp)
target_link_libraries(deform-arap PRIVATE deform_dev_compiled)

if(DEFORM_BUILD_TESTS)
  # Runs PROG with ARGN; passes when it exits with `code` and stderr matches `regex`.
  function(cli_expect name prog code regex)
    list(JOIN ARGN "|" _args)
    add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} -DPROG=$<TARGET_FILE:${prog}> "-DARGS=${_args}"
             -DEXPECT_CODE=${code} "-DEXPECT_STDERR=${regex}" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
  endfunction()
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
  add_test(NAME cli_arap_plain_iterations
    COMMAND deform-arap ${CMAKE_CURRENT_SOURCE_DIR}/testdata/strip.obj --fix "x<0.05" --move "x>0.95"
            --by 0,0.3,0 --acceleration none --iterations 5 --tolerance 0 -o ${_work}/strip_plain.obj)
  set_tests_properties(cli_arap_plain_iterations PROPERTIES ENVIRONMENT DEFORM_PROGRESS=1
    PASS_REGULAR_EXPRESSION "iteration +5 +energy")
  cli_expect(cli_arap_rejects_bad_acceleration deform-arap 2 "--acceleration: unknown method 'newton'"
             ${CMAKE_CURRENT_SOURCE_DIR}/testdata/strip.obj --fix "x<0.05" --acceleration newton -o ${_work}/x.obj)
  cli_expect(cli_arap_rejects_empty_mesh deform-arap 1 "empty.obj: no vertices"
             ${CMAKE_CURRENT_SOURCE_DIR}/testdata/empty.obj --fix "y<0.1" -o ${_work}/x.obj)
  # A rotation axis is normalised without overflow, whatever its length.
  cli_expect(cli_arap_long_rotation_axis deform-arap 0 "converged"
             ${CMAKE_CURRENT_SOURCE_DIR}/testdata/strip.obj --fix "x<0.05" --move "x>0.95" --rotate 1e200,0,0,30
             -o ${_work}/strip_long_axis.obj)
  # Vertices that no face uses are no error; the default stopping rule ends the solve.
  cli_expect(cli_arap_unreferenced_vertices deform-arap 0 "2 vertices used by no face.*converged: the last iteration moved no vertex"
             ${CMAKE_CURRENT_SOURCE_DIR}/testdata/strip_unreferenced.obj --fix "x<0.05" --move "x>0.95" --by 0,0.3,0
             -o ${_work}/strip_unreferenced_out.obj)
  # The real meshes beside the checkout, with the flags a new user types first.
  get_filename_component(_meshes "${PROJECT_SOURCE_DIR}/../shared/meshes" ABSOLUTE)
  # --by is a quarter of each mesh's bounding-box diagonal.
  foreach(_case "spot|0.647" "teapot|2.051" "nefertiti|164.5")
    string(REPLACE "|" ";" _case "${_case}")
    list(GET _case 0 _mesh)
    list(GET _case 1 _by)
    if(EXISTS ${_meshes}/${_mesh}.obj)
      cli_expect(cli_arap_real_${_mesh} deform-arap 0 "converged"
                 ${_meshes}/${_mesh}.obj --fix "y<0.15" --move "y>0.85" --by 0,0,${_by} --rotate 0,1,0,45
                 -o ${_work}/${_mesh}_arap.obj)
    endif()
  endforeach()
  if(EXISTS ${_meshes}/teapot.obj)
    cli_expect(cli_arap_teapot_follows deform-arap 0 "components without handles: 3 followed"
               ${_meshes}/teapot.obj --fix "y<0.1" -o ${_work}/teapot_still.obj)
    cli_expect(cli_arap_teapot_unhandled_error deform-arap 1 "has no handle"
               ${_meshes}/teapot.obj --fix "y<0.1" --unhandled error -o ${_work}/x.obj)
  endif()
endif()

add_executable(deform-drop deform_drop.cpp)
target_link_libraries(deform-drop PRIVATE deform_dev_compiled)

if(DEFORM_BUILD_TESTS)
  set(_data ${CMAKE_CURRENT_SOURCE_DIR}/testdata)
  set(_frames ${_work}/drop_frames)
  add_test(NAME cli_drop_help COMMAND deform-drop --help)
  set_tests_properties(cli_drop_help PROPERTIES PASS_REGULAR_EXPRESSION "usage: deform-drop")
  # Drops the quad cube onto the ground (0.1 diagonals = 0.1732 below it); progress
  # on, so the per-frame line runs; by frame 11 the cube rests on the ground.
  add_test(NAME cli_drop_cube
    COMMAND deform-drop ${_data}/cube.obj -o ${_frames} --frames 12 --substeps 2 --drop-height 0.1
            --ground --stiffness 0.8)
  set_tests_properties(cli_drop_cube PROPERTIES ENVIRONMENT DEFORM_PROGRESS=1 FIXTURES_SETUP drop_frames
    PASS_REGULAR_EXPRESSION "frame +11 +t 0.183 s [^\n]*lowest y -0.1732\n.*12 frames, 56 particles, [0-9]+ clusters, 22 steps")
  # The last frame parses (read back by the tool itself) with the input's counts.
  add_test(NAME cli_drop_frame_parses COMMAND deform-drop ${_frames}/frame_0011.obj -o ${_work}/drop_reread --frames 1)
  set_tests_properties(cli_drop_frame_parses PROPERTIES FIXTURES_REQUIRED drop_frames
    PASS_REGULAR_EXPRESSION "frame_0011.obj: 56 vertices, 108 triangles")
  add_test(NAME cli_drop_implicit_kring
    COMMAND deform-drop ${_data}/cube.obj -o ${_work}/drop_implicit --frames 4 --integrator implicit
            --clusters kring --rings 1 --mode linear --pin "y>0.9" --mass uniform)
  set_tests_properties(cli_drop_implicit_kring PROPERTIES
    PASS_REGULAR_EXPRESSION "56 particles, 56 clusters \\(k-ring\\), 16 pinned.*4 frames")

  # Bad arguments exit 2, failed files 1; the message names the problem.
  function(drop_expect name code regex)
    cli_expect(${name} deform-drop ${code} ${regex} ${ARGN})
  endfunction()
  drop_expect(cli_drop_rejects_bad_stiffness 2 "--stiffness: '1.5' is not a number in \\[0, 1\\]"
              ${_data}/cube.obj -o ${_work}/x --stiffness 1.5)
  drop_expect(cli_drop_rejects_bad_integrator 2 "--integrator: unknown value 'verlet'"
              ${_data}/cube.obj -o ${_work}/x --integrator verlet)
  drop_expect(cli_drop_rejects_bad_frames 2 "--frames: '2.5' is not a whole number"
              ${_data}/cube.obj -o ${_work}/x --frames 2.5)
  drop_expect(cli_drop_rejects_bad_pin 2 "--pin: 'q<3': a rule starts with x, y or z"
              ${_data}/cube.obj -o ${_work}/x --pin "q<3")
  drop_expect(cli_drop_rejects_missing_output 2 "no output folder" ${_data}/cube.obj)
  drop_expect(cli_drop_rejects_unknown_option 2 "unknown option '--bogus'" ${_data}/cube.obj -o ${_work}/x --bogus)
  drop_expect(cli_drop_rejects_missing_file 1 "cannot open '.*does_not_exist.obj'"
              ${_work}/does_not_exist.obj -o ${_work}/x)
  drop_expect(cli_drop_rejects_broken_obj 1 "broken.obj.*line 4" ${_data}/broken.obj -o ${_work}/x)
  drop_expect(cli_drop_rejects_empty_mesh 1 "empty.obj: no vertices" ${_data}/empty.obj -o ${_work}/x)
  drop_expect(cli_drop_rejects_huge_extent 1 "huge.obj: the bounding box is too large" ${_data}/huge.obj -o ${_work}/x)
  # Real meshes, and one with vertices that no face uses, drop with the default flags.
  drop_expect(cli_drop_unreferenced_vertices 0 "5 frames, 107 particles" ${_data}/strip_unreferenced.obj
              -o ${_work}/drop_unreferenced --frames 5)
  foreach(_mesh spot teapot nefertiti)
    if(EXISTS ${_meshes}/${_mesh}.obj)
      drop_expect(cli_drop_real_${_mesh} 0 "5 frames, [0-9]+ particles" ${_meshes}/${_mesh}.obj
                  -o ${_work}/drop_${_mesh} --frames 5)
    endif()
  endforeach()
endif()
