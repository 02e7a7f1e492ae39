# The core: plain C++17, no Python. One algorithm per header in include/mimic.
add_library(mimic_core STATIC
  src/bounded_least_squares.cpp
  src/clone_thesis.cpp
  src/closest_point_bvh.cpp
  src/deformation_transfer.cpp
  src/embree_scene.cpp
  src/fold_repair.cpp
  src/harmonic_extension.cpp
  src/kdtree.cpp
  src/landmark_constraints.cpp
  src/loop_subdivision.cpp
  src/match_rejection.cpp
  src/mesh_boundary.cpp
  src/mesh_topology.cpp
  src/motion_analysis.cpp
  src/motion_vectors.cpp
  src/nonrigid_icp.cpp
  src/normals.cpp
  src/procrustes.cpp
  src/projection.cpp
  src/rbf_warp.cpp
  src/region_distance.cpp
  src/shape_model_fit.cpp
  src/smoothing.cpp
  src/snap_to_surface.cpp
  src/triangle_bvh.cpp
)
target_include_directories(mimic_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mimic_core
  PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX
  PRIVATE OpenSubdiv::osdCPU nanoflann::nanoflann embree CHOLMOD::CHOLMOD)
# -fno-optimize-strlen: GCC's string pass otherwise turns an allocation followed by zeroing (an
# Eigen ::Zero) into calloc, whose fresh pages are first read as the shared zero page and then
# copied on the first write, each copy flushing the TLBs of every thread of the process, which
# slowed the building of a dense scan's search structures (docs/architecture.md).
target_compile_options(mimic_core PRIVATE -Wall -Wextra -Wpedantic
                                          $<$<CXX_COMPILER_ID:GNU>:-fno-optimize-strlen>)
# GCC notes that 8-float vectors would pass between functions differently without AVX. In the
# closest-point search they pass only within its AVX2 version, where everything is inlined.
set_source_files_properties(src/closest_point_bvh.cpp PROPERTIES
                            COMPILE_OPTIONS $<$<CXX_COMPILER_ID:GNU>:-Wno-psabi>)
