# Physics benchmarks (Google Benchmark): RK4 plant step, 400-day natural damping, 25-h maneuver.
# scripts/bench-physics.sh runs this and bench/physics/scipy_natural.py in the same run.
add_executable(tether_bench_physics physics_bench.cpp)
target_link_libraries(tether_bench_physics PRIVATE tether_common benchmark::benchmark)

# Cost of each truth-plant effect per RK4 step (effect 0 = the paper's physics, same run).
add_executable(tether_bench_effects effects_bench.cpp)
target_link_libraries(tether_bench_effects PRIVATE tether_common benchmark::benchmark)
# The thermal truth effects per plant substep (thermal 0 = the paper's substep, same run).
target_sources(tether_bench_effects PRIVATE thermal_bench.cpp)

# One minimum-time plan: phase-plane brackets against the grid scan (same run).
add_executable(tether_bench_plan plan_bench.cpp)
target_link_libraries(tether_bench_plan PRIVATE tether_common benchmark::benchmark)
