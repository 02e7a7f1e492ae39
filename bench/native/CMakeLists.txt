# Peers of the core's own search structures, run by bench/speed.py (bench/run speed).
add_executable(mimic_bench_peers peers.cpp)
target_link_libraries(mimic_bench_peers PRIVATE mimic_core embree)
# The core's private Embree scene builder (src/embree_scene.h), so that the peer uses its build.
target_include_directories(mimic_bench_peers PRIVATE ${CMAKE_SOURCE_DIR}/native/src)
target_compile_options(mimic_bench_peers PRIVATE -Wall -Wextra)
