# FindCHOLMOD
# -----------
# Finds SuiteSparse's CHOLMOD and defines the imported target CHOLMOD::CHOLMOD.
#
# SuiteSparse >= 7 ships CMake configs (SuiteSparse::CHOLMOD); those are used
# when present. Older releases (Debian 12 ships 5.12) have none, so the
# libraries are located by hand together with the BLAS/LAPACK they need.
#
# Result variables: CHOLMOD_FOUND, CHOLMOD_INCLUDE_DIR, CHOLMOD_LIBRARIES.

if(TARGET CHOLMOD::CHOLMOD)
  set(CHOLMOD_FOUND TRUE)
  return()
endif()

find_package(CHOLMOD CONFIG QUIET NO_MODULE)
if(TARGET SuiteSparse::CHOLMOD)
  add_library(CHOLMOD::CHOLMOD INTERFACE IMPORTED)
  set_target_properties(CHOLMOD::CHOLMOD PROPERTIES INTERFACE_LINK_LIBRARIES SuiteSparse::CHOLMOD)
  set(CHOLMOD_FOUND TRUE)
  return()
endif()

find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse ufsparse)
set(_cholmod_parts cholmod amd camd colamd ccolamd suitesparseconfig)
set(CHOLMOD_LIBRARIES)
set(_cholmod_missing)
foreach(_part IN LISTS _cholmod_parts)
  find_library(CHOLMOD_${_part}_LIBRARY NAMES ${_part})
  mark_as_advanced(CHOLMOD_${_part}_LIBRARY)
  if(CHOLMOD_${_part}_LIBRARY)
    list(APPEND CHOLMOD_LIBRARIES ${CHOLMOD_${_part}_LIBRARY})
  elseif(NOT _part MATCHES "camd|ccolamd")
    list(APPEND _cholmod_missing ${_part})
  endif()
endforeach()

include(CMakeFindDependencyMacro)
find_package(LAPACK QUIET)
find_package(BLAS QUIET)

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(CHOLMOD
  REQUIRED_VARS CHOLMOD_INCLUDE_DIR CHOLMOD_cholmod_LIBRARY CHOLMOD_suitesparseconfig_LIBRARY)
mark_as_advanced(CHOLMOD_INCLUDE_DIR)

if(CHOLMOD_FOUND AND NOT TARGET CHOLMOD::CHOLMOD)
  add_library(CHOLMOD::CHOLMOD INTERFACE IMPORTED)
  set(_cholmod_link ${CHOLMOD_LIBRARIES})
  if(LAPACK_FOUND)
    list(APPEND _cholmod_link ${LAPACK_LIBRARIES})
  endif()
  if(BLAS_FOUND)
    list(APPEND _cholmod_link ${BLAS_LIBRARIES})
  endif()
  set_target_properties(CHOLMOD::CHOLMOD PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${CHOLMOD_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${_cholmod_link}")
endif()
