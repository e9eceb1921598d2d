# Tests of the offline simulator and of the config loader it uses.
add_executable(test_sim_config test_config.cpp)
target_link_libraries(test_sim_config PRIVATE tether_common GTest::gtest_main)
gtest_discover_tests(test_sim_config TEST_PREFIX "sim.config." DISCOVERY_TIMEOUT 30)

# Runs the real tether-sim binary.
add_executable(test_sim_cli test_cli.cpp)
target_link_libraries(test_sim_cli PRIVATE tether_warnings nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(test_sim_cli PRIVATE TETHER_SIM_PATH="$<TARGET_FILE:tether-sim>")
add_dependencies(test_sim_cli tether-sim)
gtest_discover_tests(test_sim_cli TEST_PREFIX "sim.cli." DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60)

# tether-sim ladder and the "physics" key: the truth plant's effects offline.
find_program(TETHER_PYTHON3 NAMES python3 REQUIRED)
add_test(NAME sim.truth_ladder_and_physics_key
         COMMAND ${TETHER_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/truth_ladder_test.py $<TARGET_FILE:tether-sim>)
set_tests_properties(sim.truth_ladder_and_physics_key PROPERTIES TIMEOUT 120)
