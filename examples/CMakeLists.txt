# Every examples/*.cpp becomes an executable of the same name; tools/ holds
# the command-line programs.
file(GLOB DEFORM_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src IN LISTS DEFORM_EXAMPLE_SOURCES)
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE deform_dev_compiled)
endforeach()
