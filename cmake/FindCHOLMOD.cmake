# Finds SuiteSparse's CHOLMOD (Debian: libsuitesparse-dev) and defines CHOLMOD::CHOLMOD.
# Eigen's CholmodSupport uses it for the supernodal Cholesky factorisations of the fitting
# systems, faster than Eigen's own simplicial one on a head template (docs/architecture.md).
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
find_library(CHOLMOD_LIBRARY NAMES cholmod)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(CHOLMOD REQUIRED_VARS CHOLMOD_LIBRARY CHOLMOD_INCLUDE_DIR)
include(${CMAKE_CURRENT_LIST_DIR}/ImportedLibrary.cmake)
if(CHOLMOD_FOUND)
  mimic_imported_library(CHOLMOD::CHOLMOD ${CHOLMOD_LIBRARY} ${CHOLMOD_INCLUDE_DIR})
endif()
mark_as_advanced(CHOLMOD_INCLUDE_DIR CHOLMOD_LIBRARY)
