# Gateway and fault tools.
# tether_can_gw: the pure impairment logic (no sockets, no clock), the two-port Gateway that
# moves frames between two Bus objects through it, E2E frame forging for spurious frames, and the
# newest-simulation-time tracker of the injectors (sim_clock).
add_library(tether_can_gw STATIC impair.cpp gateway.cpp spoof.cpp sim_clock.cpp)
target_link_libraries(tether_can_gw PUBLIC tether_warnings tether_can_bus tether_can_codec)

# tether_can_gw_control: the gateway's control socket (AF_UNIX datagrams, peer-checked).
add_library(tether_can_gw_control STATIC control_socket.cpp)
target_link_libraries(tether_can_gw_control PUBLIC tether_warnings)

# tether-gw: the gateway process (bus A <-> bus B, impairments, control socket).
add_executable(tether-gw gw_main.cpp)
target_link_libraries(tether-gw PRIVATE tether_can_gw tether_can_gw_control tether_common CLI11::CLI11)

# tether-canutil: send / dump / replay / flood / spoof on any bus spec (the unix bus too).
add_executable(tether-canutil canutil_main.cpp)
target_link_libraries(tether-canutil PRIVATE tether_can_gw tether_common CLI11::CLI11)

# tether-fault: the plant's fault-injection frame (sensor/actuator faults) from the command line.
add_executable(tether-fault fault_main.cpp)
target_link_libraries(tether-fault PRIVATE tether_can_gw tether_common CLI11::CLI11)
