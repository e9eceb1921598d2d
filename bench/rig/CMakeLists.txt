# Rig benchmarks: scripts/bench-rig.sh drives these together with tether-plant / tether-fw.
add_executable(rig_bus_pingpong bus_pingpong.cpp)
target_link_libraries(rig_bus_pingpong PRIVATE tether_can_bus tether_common tether_warnings)
add_executable(rig_slice_exec slice_exec.cpp)
target_link_libraries(rig_slice_exec PRIVATE tether_common tether_warnings)
# A stall detector with times (cyclictest-like), beside tether-fw in bench-rig's jitter blocks.
add_executable(rig_stall_detector stall_detector.cpp)
target_link_libraries(rig_stall_detector PRIVATE tether_common tether_warnings)
