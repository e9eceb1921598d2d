# Benchmarks of can/ (Google Benchmark). One executable per entry; append new ones below.
add_executable(bench_can_codec codec_bench.cpp)
target_link_libraries(bench_can_codec PRIVATE tether_can_codec benchmark::benchmark)
# Bus engineer: two-process ping-pong, unix: bus vs raw AF_UNIX floor (and vcan0 when present).
add_executable(tether_bench_pingpong pingpong.cpp)
target_link_libraries(tether_bench_pingpong PRIVATE tether_can_bus tether_warnings)
# SecOC authentication: ns per protected frame (CMAC, sign, verify, replay rejection).
add_executable(bench_can_secoc secoc_bench.cpp)
target_link_libraries(bench_can_secoc PRIVATE tether_can_codec benchmark::benchmark)
