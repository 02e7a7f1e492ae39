# GoogleTest tests of the core, one file per header (test_<header>.cpp), run by ctest.
add_executable(mimic_native_tests
  fixtures.cpp
  test_bounded_least_squares.cpp
  test_clone_thesis.cpp
  test_deformation_transfer.cpp
  test_distance_point_triangle.cpp
  test_fold_repair.cpp
  test_harmonic_extension.cpp
  test_kdtree.cpp
  test_landmark_constraints.cpp
  test_loop_subdivision.cpp
  test_match_rejection.cpp
  test_mesh_boundary.cpp
  test_mesh_topology.cpp
  test_motion_analysis.cpp
  test_motion_vectors.cpp
  test_nonrigid_icp.cpp
  test_normals.cpp
  test_procrustes.cpp
  test_projection.cpp
  test_rbf_warp.cpp
  test_region_distance.cpp
  test_shape_model_fit.cpp
  test_smoothing.cpp
  test_snap_to_surface.cpp
  test_triangle_bvh.cpp
)
target_link_libraries(mimic_native_tests PRIVATE mimic_core GTest::gtest_main)
include(GoogleTest)
gtest_discover_tests(mimic_native_tests DISCOVERY_TIMEOUT 60)
