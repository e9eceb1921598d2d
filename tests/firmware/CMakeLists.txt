# Tests of firmware/ (tether_fw): controller modes and faults, closed loop with the physics,
# rate-loop arithmetic, FwNode (frames over the mem: bus), lockstep driver, reporter, command-line and operator validation.
add_executable(tether_fw_tests
  controller_modes_test.cpp
  controller_checks_test.cpp
  controller_closed_loop_test.cpp
  controller_mintime_test.cpp
  controller_resume_test.cpp
  controller_maneuver_gate_test.cpp
  fw_restart_seen_by_plant_test.cpp
  rate_loop_test.cpp
  fw_node_test.cpp
  fw_node_secoc_test.cpp
  fw_node_law_test.cpp
  lockstep_test.cpp
  lockstep_rig_test.cpp
  reporter_test.cpp
  cli_test.cpp)
target_link_libraries(tether_fw_tests PRIVATE tether_fw tether_plant GTest::gtest_main)
gtest_discover_tests(tether_fw_tests DISCOVERY_TIMEOUT 60)
# StateFile.* (the state-file writer) and FwApp.* (tether-fw's run, asynchronous logging): the
# threaded ones, their own executable, so that the ThreadSanitizer build (scripts/test.sh's stage
# 3b, which runs only these and the other threaded suites) compiles 2 test sources, not 17.
add_executable(tether_fw_app_tests state_file_test.cpp fw_app_test.cpp)
target_link_libraries(tether_fw_app_tests PRIVATE tether_fw tether_plant GTest::gtest_main)
gtest_discover_tests(tether_fw_app_tests DISCOVERY_TIMEOUT 60)

# The threaded parts (telemetry ring and writer); scripts/test.sh also runs them under TSan.
add_executable(tether_fw_thread_tests telemetry_threads_test.cpp)
target_link_libraries(tether_fw_thread_tests PRIVATE tether_fw GTest::gtest_main Threads::Threads)
gtest_discover_tests(tether_fw_thread_tests DISCOVERY_TIMEOUT 60)

# The state estimator and its fault detection, closed around the truth plant.
add_executable(tether_fw_estimator_tests estimator_test.cpp estimator_torque_scale_test.cpp fdi_test.cpp controller_estimator_test.cpp
               controller_estimator_realtime_test.cpp controller_estimator_mintime_test.cpp)
target_link_libraries(tether_fw_estimator_tests PRIVATE tether_fw tether_plant GTest::gtest_main)
gtest_discover_tests(tether_fw_estimator_tests DISCOVERY_TIMEOUT 60)

# A lockstep period that is not a whole millisecond is refused by both programs, never a hang.
if(TARGET tether-plant AND TARGET tether-fw)
  find_program(TETHER_PYTHON3 NAMES python3 REQUIRED)
  add_test(NAME firmware.lockstep_period_refused_or_runs_never_hangs
           COMMAND ${TETHER_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/lockstep_period_test.py
                   $<TARGET_FILE:tether-fw> $<TARGET_FILE:tether-plant>)
  set_tests_properties(firmware.lockstep_period_refused_or_runs_never_hangs PROPERTIES TIMEOUT 300)
endif()

# Controller and plant with different shared values: tether-fw refuses (exit 2, naming the value).
if(TARGET tether-plant AND TARGET tether-fw)
  add_test(NAME firmware.config_digest_mismatch_refused_equal_runs
           COMMAND ${TETHER_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/config_digest_test.py
                   $<TARGET_FILE:tether-fw> $<TARGET_FILE:tether-plant>)
  set_tests_properties(firmware.config_digest_mismatch_refused_equal_runs PROPERTIES TIMEOUT 300)
endif()

# The estimator's fast positive-definiteness check against Eigen's pivoting LDLT.
add_executable(tether_fw_psd_check_tests psd_check_test.cpp)
target_link_libraries(tether_fw_psd_check_tests PRIVATE tether_fw GTest::gtest_main)
gtest_discover_tests(tether_fw_psd_check_tests DISCOVERY_TIMEOUT 60)

# The minimum-time law after an outage longer than its maneuver (detumble, re-plan), in-process.
add_executable(tether_fw_mintime_outage_tests controller_mintime_outage_test.cpp)
target_link_libraries(tether_fw_mintime_outage_tests PRIVATE tether_fw tether_plant GTest::gtest_main)
gtest_discover_tests(tether_fw_mintime_outage_tests DISCOVERY_TIMEOUT 60)
