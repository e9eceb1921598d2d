add_executable(tether_common_tests
  params_test.cpp
  physics_test.cpp
  invariants_test.cpp
  equilibria_test.cpp
  control_test.cpp
  simulate_test.cpp
  json_test.cpp
  cli_error_test.cpp
  truth_effects_test.cpp
  thermal_test.cpp
  field_test.cpp
  oml_test.cpp
  plan_test.cpp
  plan_opt_test.cpp
  realtime_test.cpp
  round_trip_test.cpp)
target_link_libraries(tether_common_tests PRIVATE tether_common GTest::gtest_main)
gtest_discover_tests(tether_common_tests DISCOVERY_TIMEOUT 60)
