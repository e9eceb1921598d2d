# Tests of the offline simulator and of the config loader it uses.
add_executable(test_sim_config test_config.cpp)
target_link_libraries(test_sim_config PRIVATE tether_common GTest::gtest_main)
gtest_discover_tests(test_sim_config DISCOVERY_TIMEOUT 30)
