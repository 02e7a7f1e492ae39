# Peers of the core's own search structures, run by bench/speed.py (bench/run speed).
add_executable(mimic_bench_peers peers.cpp)
target_link_libraries(mimic_bench_peers PRIVATE mimic_core embree)
target_compile_options(mimic_bench_peers PRIVATE -Wall -Wextra)
