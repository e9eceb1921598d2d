# Benchmarks of can/ (Google Benchmark). One executable per entry; append new ones below.
add_executable(bench_can_codec codec_bench.cpp)
target_link_libraries(bench_can_codec PRIVATE tether_can_codec benchmark::benchmark)
