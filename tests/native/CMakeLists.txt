# GoogleTest tests of the core, one file per header (test_<header>.cpp), run by ctest.
add_executable(mimic_native_tests
  fixtures.cpp
  test_kdtree.cpp
  test_loop_subdivision.cpp
  test_procrustes.cpp
  test_rbf_warp.cpp
)
target_link_libraries(mimic_native_tests PRIVATE mimic_core GTest::gtest_main)
include(GoogleTest)
gtest_discover_tests(mimic_native_tests DISCOVERY_TIMEOUT 60)
