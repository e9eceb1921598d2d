# Benchmarks of can/: the bus engineer's ping-pong (the codec engineer adds the codec bench).
add_executable(tether_bench_pingpong pingpong.cpp)
target_link_libraries(tether_bench_pingpong PRIVATE tether_can_bus tether_warnings)
