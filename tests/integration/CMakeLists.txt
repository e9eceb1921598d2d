# Integration tests: the real processes (tether-plant, tether-fw, tether-cmd) over a real bus,
# checked against tether-sim. Each scenario is one ctest test (rig_test.py SCENARIO).
if(NOT (TARGET tether-plant AND TARGET tether-fw AND TARGET tether-cmd AND TARGET tether-sim))
  message(STATUS "tests/integration: needs tether-plant, tether-fw, tether-cmd and tether-sim targets")
  return()
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(RIG_TEST ${CMAKE_CURRENT_SOURCE_DIR}/rig_test.py)
set(RIG_BINS --plant $<TARGET_FILE:tether-plant> --fw $<TARGET_FILE:tether-fw>
             --cmd $<TARGET_FILE:tether-cmd> --sim $<TARGET_FILE:tether-sim>)
foreach(s lockstep_matches_sim lockstep_sigstop realtime_x1800 realtime_x720 realtime_sigstop
          target_change clean_shutdown controller_restart law_switch_lockstep)
  add_test(NAME integration.${s} COMMAND ${Python3_EXECUTABLE} ${RIG_TEST} ${s} ${RIG_BINS} --bus unix)
  set(labels integration)
  if(s MATCHES "^realtime_")
    # Wall-clock scenarios: they check timing behaviour, so scripts/test.sh runs them in the
    # release stage only (under ASan's slowdown they would measure the sanitizer).
    list(APPEND labels realtime)
  endif()
  set_tests_properties(integration.${s} PROPERTIES LABELS "${labels}" TIMEOUT 90 RUN_SERIAL TRUE)
endforeach()
add_test(NAME integration.vcan_lockstep COMMAND ${Python3_EXECUTABLE} ${RIG_TEST} vcan_lockstep ${RIG_BINS} --bus vcan)
set_tests_properties(integration.vcan_lockstep PROPERTIES LABELS "vcan;integration" TIMEOUT 300 RUN_SERIAL TRUE)
