# tether-mc: the library's unit tests, the program end to end (with one rig run), and the
# Slurm job-array test on a single-node cluster started by the test (label slurm).
add_executable(test_mc rng_test.cpp campaign_test.cpp run_test.cpp mc_cli_test.cpp spawn_test.cpp
                       die_with_parent.cpp)
target_link_libraries(test_mc PRIVATE tether_mc GTest::gtest_main)
target_compile_definitions(test_mc PRIVATE TETHER_PLANT_PATH="$<TARGET_FILE:tether-plant>"
                                           TETHER_FW_PATH="$<TARGET_FILE:tether-fw>")
add_dependencies(test_mc tether-plant tether-fw)
gtest_discover_tests(test_mc TEST_PREFIX "mc." DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)

# A real single-node Slurm cluster started and stopped by the test (root, slurm-wlm, munge).
add_test(NAME mc.slurm_array_merge_equals_local_run
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_array_test.sh $<TARGET_FILE:tether-mc>
                 ${CMAKE_CURRENT_SOURCE_DIR}/slurm_small.toml ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(mc.slurm_array_merge_equals_local_run PROPERTIES LABELS slurm TIMEOUT 240
                     RUN_SERIAL TRUE)

# The minimum-time law in campaigns (the shipped examples/mc/*_mintime.toml files).
add_executable(test_mc_mintime mintime_campaign_test.cpp)
target_link_libraries(test_mc_mintime PRIVATE tether_mc GTest::gtest_main)
target_compile_definitions(test_mc_mintime PRIVATE
                           TETHER_EXAMPLES_MC_DIR="${PROJECT_SOURCE_DIR}/examples/mc")
gtest_discover_tests(test_mc_mintime TEST_PREFIX "mc." DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)
