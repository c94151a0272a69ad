# API reference with Doxygen (included by the top-level CMakeLists.txt).
#   deform_docs        HTML into <build>/docs/api/html (part of ALL: about 0.2 s)
#   api_docs_complete  ctest: fails when doxygen finds an undocumented public
#                      entity in include/deform (detail/ and detail:: are internal)
find_package(Doxygen QUIET)
set(_deform_docs_default OFF)
if(DEFORM_TOP_LEVEL AND DOXYGEN_FOUND)
  set(_deform_docs_default ON)
endif()
option(DEFORM_BUILD_DOCS "Build the Doxygen API reference (target deform_docs)" ${_deform_docs_default})
if(NOT DEFORM_BUILD_DOCS)
  return()
endif()
if(NOT DOXYGEN_FOUND)
  message(WARNING "DEFORM_BUILD_DOCS is ON but doxygen was not found: no deform_docs target")
  return()
endif()

set(_docs_dir ${PROJECT_BINARY_DIR}/docs)
# Two configurations: the HTML target and the check write to separate folders,
# so a ctest run never races a build of deform_docs.
foreach(_kind api check)
  set(DEFORM_DOCS_OUTPUT ${_docs_dir}/${_kind})
  configure_file(${PROJECT_SOURCE_DIR}/docs/Doxyfile.in ${_docs_dir}/Doxyfile.${_kind} @ONLY)
endforeach()

file(GLOB_RECURSE _deform_doc_inputs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/deform/*.hpp)
list(APPEND _deform_doc_inputs ${PROJECT_SOURCE_DIR}/docs/api.dox ${_docs_dir}/Doxyfile.api)
add_custom_command(OUTPUT ${_docs_dir}/api/html/index.html
  COMMAND ${DOXYGEN_EXECUTABLE} ${_docs_dir}/Doxyfile.api
  DEPENDS ${_deform_doc_inputs}
  COMMENT "Doxygen API reference -> ${_docs_dir}/api/html/index.html"
  VERBATIM)
add_custom_target(deform_docs ALL DEPENDS ${_docs_dir}/api/html/index.html)

if(DEFORM_BUILD_TESTS)
  add_test(NAME api_docs_complete COMMAND ${DOXYGEN_EXECUTABLE} ${_docs_dir}/Doxyfile.check)
  set_tests_properties(api_docs_complete PROPERTIES FAIL_REGULAR_EXPRESSION "is not documented")
endif()
