# Monte Carlo throughput (Google Benchmark): scripts/bench-mc.sh runs it.
add_executable(tether_bench_mc mc_bench.cpp)
target_link_libraries(tether_bench_mc PRIVATE tether_mc benchmark::benchmark)
