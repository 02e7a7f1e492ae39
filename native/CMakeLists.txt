# The core: plain C++17, no Python. One algorithm per header in include/mimic.
add_library(mimic_core STATIC
  src/closest_point_bvh.cpp
  src/expression_transfer.cpp
  src/kdtree.cpp
  src/loop_subdivision.cpp
  src/mesh_topology.cpp
  src/nonrigid_icp.cpp
  src/procrustes.cpp
  src/projection.cpp
  src/rbf_warp.cpp
  src/smoothing.cpp
  src/triangle_bvh.cpp
)
target_include_directories(mimic_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mimic_core
  PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX
  PRIVATE OpenSubdiv::osdCPU nanoflann::nanoflann embree CHOLMOD::CHOLMOD)
target_compile_options(mimic_core PRIVATE -Wall -Wextra -Wpedantic)
