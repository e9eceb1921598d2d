add_executable(test_can_gw impair_test.cpp gateway_test.cpp spoof_test.cpp sim_clock_test.cpp
                           control_socket_test.cpp)
target_link_libraries(test_can_gw PRIVATE tether_can_gw tether_can_gw_control GTest::gtest_main)
# Prefixed so that `ctest -R gw` selects them (the suites are named Gateway, Impairer, ...).
gtest_discover_tests(test_can_gw TEST_PREFIX "can_gw." DISCOVERY_TIMEOUT 30)

# The programs' machine-readable output: tether-fault's and tether-canutil's injection JSON
# lines, tether-gw's JSON summary keys (real binaries on the AF_UNIX bus).
find_program(TETHER_PYTHON3 NAMES python3 REQUIRED)
add_test(NAME can_gw.programs_print_machine_readable_lines
         COMMAND ${TETHER_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/programs_test.py
                 --fault $<TARGET_FILE:tether-fault> --canutil $<TARGET_FILE:tether-canutil>
                 --gw $<TARGET_FILE:tether-gw>)
set_tests_properties(can_gw.programs_print_machine_readable_lines PROPERTIES TIMEOUT 120)
