# Finds OpenSubdiv's CPU library and defines the imported target OpenSubdiv::osdCPU.
#
# Debian 12's libosd-dev ships an OpenSubdivConfig.cmake whose target file also names
# libosdCPU.a and libosdGPU.a, which the package does not contain, so config mode stops with a
# fatal error. This module finds the shared library and the headers directly instead.
find_path(OpenSubdiv_INCLUDE_DIR opensubdiv/far/topologyRefiner.h)
find_library(OpenSubdiv_osdCPU_LIBRARY NAMES osdCPU)
if(OpenSubdiv_INCLUDE_DIR AND EXISTS ${OpenSubdiv_INCLUDE_DIR}/opensubdiv/version.h)
  # version.h has `#define OPENSUBDIV_VERSION_NUMBER 30500` for 3.5.0.
  file(STRINGS ${OpenSubdiv_INCLUDE_DIR}/opensubdiv/version.h _osd_version
       REGEX "^#define OPENSUBDIV_VERSION_NUMBER [0-9]+")
  string(REGEX REPLACE ".* ([0-9]+)$" "\\1" _osd_number "${_osd_version}")
  math(EXPR _osd_major "${_osd_number} / 10000")
  math(EXPR _osd_minor "(${_osd_number} / 100) % 100")
  math(EXPR _osd_patch "${_osd_number} % 100")
  set(OpenSubdiv_VERSION ${_osd_major}.${_osd_minor}.${_osd_patch})
endif()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(OpenSubdiv
  REQUIRED_VARS OpenSubdiv_osdCPU_LIBRARY OpenSubdiv_INCLUDE_DIR
  VERSION_VAR OpenSubdiv_VERSION)
include(${CMAKE_CURRENT_LIST_DIR}/ImportedLibrary.cmake)
if(OpenSubdiv_FOUND)
  mimic_imported_library(OpenSubdiv::osdCPU ${OpenSubdiv_osdCPU_LIBRARY} ${OpenSubdiv_INCLUDE_DIR})
endif()
mark_as_advanced(OpenSubdiv_INCLUDE_DIR OpenSubdiv_osdCPU_LIBRARY)
