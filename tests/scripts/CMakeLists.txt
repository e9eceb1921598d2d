# Tests of scripts/setup-vcan.sh, scripts/vcan-vm.sh, scripts/vcan-tests.sh and the frame injectors
# (scripts/fault-spoof.sh, fault-flood.sh, fault-replay.sh).
#   label vcan: need a real vcan0/vcan1 (scripts/vcan-tests.sh runs them natively or in the VM);
#   label vm:   boot the qemu VM from the host (6-15 s each under TCG); keep them few;
#   no label:   plain host tests, no VM.
set(TETHER_SCRIPT_TESTS_DIR ${CMAKE_CURRENT_SOURCE_DIR})
get_filename_component(TETHER_REPO_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
set(TETHER_SCRIPT_WORK_DIR ${CMAKE_CURRENT_BINARY_DIR}/work)
find_program(TETHER_BASH bash REQUIRED)
set(TETHER_SYSTEM_PYTHON /usr/bin/python3)

function(tether_script_test name label timeout_s)
  add_test(NAME ${name} COMMAND ${ARGN})
  set_tests_properties(${name} PROPERTIES TIMEOUT ${timeout_s})
  if(label)
    set_tests_properties(${name} PROPERTIES LABELS ${label})
  endif()
endfunction()

# vcan: the VM path (or a host with CAN) really has working SocketCAN.
tether_script_test(scripts.vcan.candump_sees_cansend vcan 60
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/vcan_candump_sees_cansend.sh)
tether_script_test(scripts.vcan.vcan0_vcan1_up vcan 30
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/vcan_interfaces_up.sh)
tether_script_test(scripts.vcan.af_can_socket_round_trip vcan 30
  ${TETHER_SYSTEM_PYTHON} ${TETHER_SCRIPT_TESTS_DIR}/vcan_af_can_roundtrip.py)
tether_script_test(scripts.setup_vcan.creates_raises_and_is_idempotent_with_vcan vcan 60
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/setup_vcan_in_vcan_kernel.sh ${TETHER_REPO_ROOT})
tether_script_test(scripts.setup_vcan.non_root_refused_with_vcan vcan 60
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/setup_vcan_non_root.sh ${TETHER_REPO_ROOT})

# Host tests, no VM.
tether_script_test(scripts.setup_vcan.host_outcome_explained "" 60
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/setup_vcan_host.sh ${TETHER_REPO_ROOT})
tether_script_test(scripts.setup_vcan.non_root_refused "" 60
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/setup_vcan_non_root.sh ${TETHER_REPO_ROOT})
tether_script_test(scripts.vcan_vm.bad_usage_refused "" 60
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/vcan_vm_usage.sh ${TETHER_REPO_ROOT}
  ${TETHER_SCRIPT_WORK_DIR}/usage)

# The injectors (fault-spoof.sh, fault-flood.sh, fault-replay.sh -> tether-canutil) say at which
# simulation time their first frame went out (unix bus, no VM).
tether_script_test(scripts.fault_injectors.report_first_frame_sim_time "" 90
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/fault_injectors_sim_time.sh ${TETHER_REPO_ROOT}
  ${TETHER_SCRIPT_WORK_DIR}/injectors-sim-time)
set_tests_properties(scripts.fault_injectors.report_first_frame_sim_time PROPERTIES
  ENVIRONMENT "TETHER_BIN_DIR=${CMAKE_BINARY_DIR}")

# vm: boot the VM (the kernel and initramfs are cached in build/vcan-vm after the first run).
tether_script_test(scripts.vcan_vm.status_streams_env_and_mounts vm 240
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/vcan_vm_run.sh ${TETHER_REPO_ROOT}
  ${TETHER_SCRIPT_WORK_DIR}/vm-streams streams)
tether_script_test(scripts.vcan_vm.false_fails_and_output_streams_live vm 240
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/vcan_vm_run.sh ${TETHER_REPO_ROOT}
  ${TETHER_SCRIPT_WORK_DIR}/vm-false false)
tether_script_test(scripts.vcan_vm.timeout_kills_vm vm 120
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/vcan_vm_run.sh ${TETHER_REPO_ROOT}
  ${TETHER_SCRIPT_WORK_DIR}/vm-timeout timeout)
tether_script_test(scripts.vcan_tests.runs_only_vcan_tests_and_fails_on_failure vm 300
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/vcan_tests_script.sh ${TETHER_REPO_ROOT}
  ${TETHER_SCRIPT_WORK_DIR}/vcan-tests)
# VM tests share the cache lock and the 2 cores: run them one at a time.
set_tests_properties(scripts.vcan_vm.status_streams_env_and_mounts scripts.vcan_vm.false_fails_and_output_streams_live
  scripts.vcan_vm.timeout_kills_vm scripts.vcan_tests.runs_only_vcan_tests_and_fails_on_failure
  PROPERTIES RESOURCE_LOCK tether_vcan_vm)

# The rig package's own unit tests (scripts/rig/, pytest from Debian's python3-pytest; no
# binaries needed): one ctest test per test module, scripts.rig.<module>.
file(GLOB TETHER_RIG_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/rig/test_*.py)
foreach(t ${TETHER_RIG_TESTS})
  get_filename_component(m ${t} NAME_WE)
  string(REGEX REPLACE "^test_" "" m ${m})
  tether_script_test(scripts.rig.${m} "" 120
    ${TETHER_SYSTEM_PYTHON} -m pytest -q -p no:cacheprovider ${t})
  set_tests_properties(scripts.rig.${m} PROPERTIES WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/rig
    ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
endforeach()

# scripts/fault-node.sh refuses a stale pid file (a reused pid) and a process that is not the
# expected program (no VM, no binaries).
tether_script_test(scripts.fault_node.stale_pid_file_refused "" 60
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/fault_node_stale_pid_file.sh ${TETHER_REPO_ROOT}
  ${TETHER_SCRIPT_WORK_DIR}/fault-node-stale)

# Wire ranges: parameters and options beyond what the frames carry are refused.
if(TARGET tether-fw AND TARGET tether-plant)
  tether_script_test(scripts.wire_ranges.beyond_the_wire_refused "" 60
    ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/wire_ranges_refused.sh $<TARGET_FILE:tether-fw>
    $<TARGET_FILE:tether-plant> ${TETHER_SCRIPT_WORK_DIR}/wire-ranges)
endif()

# The minimum-time law against a truth that differs from its model: every row of
# scripts/mintime-robustness.sh settles within 0.1 deg in at most twice the nominal time
# (27 offline runs of 6 h, about 6 s of CPU).
tether_script_test(scripts.mintime_robustness.every_row_settles_within_twice_nominal "" 300
  ${TETHER_BASH} ${TETHER_REPO_ROOT}/scripts/mintime-robustness.sh --build-dir ${CMAKE_BINARY_DIR})

# scripts/figures.sh laws: a non-empty PNG of both laws for the paper's three maneuvers and the
# side-by-side table (six offline runs and one matplotlib figure, a few seconds).
tether_script_test(scripts.figures.laws_overlay_is_a_non_empty_png "" 180
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/figures_laws_png.sh ${TETHER_REPO_ROOT} ${CMAKE_BINARY_DIR}
  ${TETHER_SCRIPT_WORK_DIR}/figures-laws)

# scripts/bench-rig.sh: a missing build folder or binary is one clear line (exit 1), not silence.
tether_script_test(scripts.bench_rig.missing_build_is_one_line "" 30
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/bench_rig_missing_binaries.sh ${TETHER_REPO_ROOT}
  ${TETHER_SCRIPT_WORK_DIR}/bench_rig)

# scripts/bench-rig.sh stopped mid-block stops every process it started (fake sleeping binaries).
tether_script_test(scripts.bench_rig.stopped_mid_block_leaves_no_process "" 60
  ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/bench_rig_stops_its_processes.sh ${TETHER_REPO_ROOT}
  ${TETHER_SCRIPT_WORK_DIR}/bench_rig_stop)
if(TETHER_BENCH)
  # rig_bus_pingpong: a bad number is one error line and exit 2 (common/cli_number.hpp).
  tether_script_test(bench.rig.pingpong_bad_number_is_one_line "" 30
    ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/rig_pingpong_bad_numbers.sh $<TARGET_FILE:rig_bus_pingpong>)
  # rig_stall_detector: the same for its numbers; a good run times every late wake-up it counts.
  tether_script_test(bench.rig.stall_detector_bad_number_is_one_line "" 30
    ${TETHER_BASH} ${TETHER_SCRIPT_TESTS_DIR}/rig_stall_detector_bad_numbers.sh $<TARGET_FILE:rig_stall_detector>)
endif()
