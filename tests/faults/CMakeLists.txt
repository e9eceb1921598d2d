# Fault scripts and the fault campaign against the real processes (unix bus; no vcan needed).
set(_fault_env "TETHER_BIN_DIR=${CMAKE_BINARY_DIR}")
add_test(NAME fault_scripts_undo_and_reject_bad_input
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fault_scripts_test.sh)
set_tests_properties(fault_scripts_undo_and_reject_bad_input PROPERTIES
  ENVIRONMENT "${_fault_env}" TIMEOUT 60 LABELS "faults")
if(TARGET tether-plant AND TARGET tether-fw AND TARGET tether-gw)
  add_test(NAME fault_campaign_quick_lockstep
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/fault-campaign.sh --quick --json --jobs 2
                   --out ${CMAKE_CURRENT_BINARY_DIR}/campaign)
  set_tests_properties(fault_campaign_quick_lockstep PROPERTIES
    ENVIRONMENT "${_fault_env}" TIMEOUT 180 LABELS "faults")
else()
  # Never skipped silently: without the rig's programs this test fails and says why.
  add_test(NAME fault_campaign_quick_lockstep
           COMMAND sh -c "echo 'fault campaign needs the tether-plant, tether-fw and tether-gw targets'; exit 1")
endif()
# The minimum-time law with the estimator, in lockstep with the faults during the maneuver
# (scripts/rig/campaign.py, MINTIME_SHIFT_S: 1000 s to 4000 s, across the plan's coast and
# brake): the rows that fell short before the coast bound per law, the last-resort rule and the
# rewind (firmware/controller.hpp; docs/faults.md), and the replayed "mode safe" (a row that
# needs a moving tether). A representative subset of the 43 rows (the whole set: 105 s):
# 25 s of wall time for the baseline and six rows with --jobs 2 on a loaded host, against 16.5 s
# for replay-command alone before.
if(TARGET tether-plant AND TARGET tether-fw AND TARGET tether-gw)
  add_test(NAME fault_campaign_mintime_lockstep
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/fault-campaign.sh --mode lockstep --law mintime
                   --jobs 2 --only sensor-stuck,sensor-stuck-plausible,sensor-bias-10deg,sensor-hold,forged-sensortime,replay-command
                   --out ${CMAKE_CURRENT_BINARY_DIR}/campaign-mintime)
  set_tests_properties(fault_campaign_mintime_lockstep PROPERTIES
    ENVIRONMENT "${_fault_env}" TIMEOUT 240 LABELS "faults")
else()
  add_test(NAME fault_campaign_mintime_lockstep
           COMMAND sh -c "echo 'fault campaign needs the tether-plant, tether-fw and tether-gw targets'; exit 1")
endif()
# The campaign's vcan-only scenarios (ip link down/up, a kernel cangw rule) need a real vcan0 and
# vcan1: label vcan, so scripts/vcan-tests.sh runs them natively or inside the qemu VM.
if(TARGET tether-plant AND TARGET tether-fw AND TARGET tether-gw)
  add_test(NAME fault_campaign_vcan
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/fault-campaign.sh --mode vcan
                   --out ${CMAKE_CURRENT_BINARY_DIR}/campaign-vcan)
  set_tests_properties(fault_campaign_vcan PROPERTIES
    ENVIRONMENT "${_fault_env}" TIMEOUT 900 LABELS "vcan;faults" RUN_SERIAL TRUE)
else()
  add_test(NAME fault_campaign_vcan
           COMMAND sh -c "echo 'fault campaign needs the tether-plant, tether-fw and tether-gw targets'; exit 1")
  set_tests_properties(fault_campaign_vcan PROPERTIES LABELS "vcan;faults")
endif()
