add_executable(test_can_gw impair_test.cpp gateway_test.cpp spoof_test.cpp sim_clock_test.cpp)
target_link_libraries(test_can_gw PRIVATE tether_can_gw GTest::gtest_main)
# Prefixed so that `ctest -R gw` selects them (the suites are named Gateway, Impairer, ...).
gtest_discover_tests(test_can_gw TEST_PREFIX "can_gw." DISCOVERY_TIMEOUT 30)
