add_executable(test_can_gw impair_test.cpp gateway_test.cpp spoof_test.cpp)
target_link_libraries(test_can_gw PRIVATE tether_can_gw GTest::gtest_main)
gtest_discover_tests(test_can_gw DISCOVERY_TIMEOUT 30)
