# Benchmarks of firmware/ (Google Benchmark): the state estimator's step.
add_executable(tether_bench_estimator estimator_bench.cpp)
target_link_libraries(tether_bench_estimator PRIVATE tether_fw benchmark::benchmark)
