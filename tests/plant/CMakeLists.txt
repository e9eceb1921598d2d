add_executable(plant_test plant_test.cpp)
target_link_libraries(plant_test PRIVATE tether_plant GTest::gtest_main)
gtest_discover_tests(plant_test DISCOVERY_TIMEOUT 30)
# The plant integrates the truth with its effects; the controller keeps the model.
add_executable(plant_truth_test plant_truth_test.cpp)
target_link_libraries(plant_truth_test PRIVATE tether_plant GTest::gtest_main)
gtest_discover_tests(plant_truth_test DISCOVERY_TIMEOUT 30)

if(TARGET tether-plant AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/plant_node_test.cpp)
  add_executable(plant_node_test plant_node_test.cpp)
  target_link_libraries(plant_node_test PRIVATE tether_plant GTest::gtest_main)
  gtest_discover_tests(plant_node_test DISCOVERY_TIMEOUT 30)
  # PlantNode with SecOC authentication over the mem: bus (attacks with and without keys).
  add_executable(plant_node_secoc_test plant_node_secoc_test.cpp)
  target_link_libraries(plant_node_secoc_test PRIVATE tether_plant GTest::gtest_main)
  gtest_discover_tests(plant_node_secoc_test DISCOVERY_TIMEOUT 30)
  # The fault schedule (tether-plant --fault) and the initial rate, without sockets.
  add_executable(plant_fault_schedule_test fault_schedule_test.cpp)
  target_link_libraries(plant_fault_schedule_test PRIVATE tether_plant GTest::gtest_main)
  gtest_discover_tests(plant_fault_schedule_test DISCOVERY_TIMEOUT 30)
endif()

# tether-plant as a program: JSON summary keys, CSV ctl_mode names, write errors after close.
if(TARGET tether-plant)
  find_program(TETHER_PYTHON3 NAMES python3 REQUIRED)
  add_test(NAME plant.program_summary_csv_and_write_errors
           COMMAND ${TETHER_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/plant_program_test.py $<TARGET_FILE:tether-plant>)
  set_tests_properties(plant.program_summary_csv_and_write_errors PROPERTIES TIMEOUT 120)
endif()

# LineWriter (background writer thread); scripts/test.sh also runs it under TSan.
if(TARGET tether_plant_io)
  add_executable(plant_line_writer_test line_writer_test.cpp)
  target_link_libraries(plant_line_writer_test PRIVATE tether_plant_io GTest::gtest_main Threads::Threads)
  gtest_discover_tests(plant_line_writer_test DISCOVERY_TIMEOUT 30)
endif()

# The thermal truth effects in the plant (tether temperature, resistor-bank heat).
add_executable(plant_thermal_test plant_thermal_test.cpp)
target_link_libraries(plant_thermal_test PRIVATE tether_plant GTest::gtest_main)
gtest_discover_tests(plant_thermal_test DISCOVERY_TIMEOUT 30)

# BacklogGate: tether-plant's loop reads a backlog from the past without ticking.
add_executable(plant_backlog_gate_test backlog_gate_test.cpp)
target_link_libraries(plant_backlog_gate_test PRIVATE tether_plant GTest::gtest_main)
gtest_discover_tests(plant_backlog_gate_test DISCOVERY_TIMEOUT 30)
