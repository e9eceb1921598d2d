# Tests of can/bus. Those that need a real CAN interface (vcan0) carry the LABEL vcan and are
# run by scripts/vcan-tests.sh (natively or inside the qemu VM).
add_executable(test_can_bus
  filter_test.cpp
  mem_bus_test.cpp
  unix_bus_test.cpp
  unix_bus_multiprocess_test.cpp
  candump_log_test.cpp
  open_bus_test.cpp
  pump_test.cpp
  batch_test.cpp
  retention_test.cpp
)
target_link_libraries(test_can_bus PRIVATE tether_can_bus tether_warnings GTest::gtest_main Threads::Threads)
find_program(LOG2ASC_EXECUTABLE log2asc)
if(NOT LOG2ASC_EXECUTABLE)
  set(LOG2ASC_EXECUTABLE "")
endif()
target_compile_definitions(test_can_bus PRIVATE
  TETHER_LOG2ASC="${LOG2ASC_EXECUTABLE}")
gtest_discover_tests(test_can_bus DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60)

add_executable(test_can_bus_vcan vcan_test.cpp)
target_link_libraries(test_can_bus_vcan PRIVATE tether_can_bus tether_warnings GTest::gtest_main)
find_program(CANSEND_EXECUTABLE cansend)
find_program(CANDUMP_EXECUTABLE candump)
if(CANSEND_EXECUTABLE AND CANDUMP_EXECUTABLE)
  target_compile_definitions(test_can_bus_vcan PRIVATE
    TETHER_CANSEND="${CANSEND_EXECUTABLE}" TETHER_CANDUMP="${CANDUMP_EXECUTABLE}")
endif()
gtest_discover_tests(test_can_bus_vcan DISCOVERY_TIMEOUT 30 PROPERTIES LABELS vcan TIMEOUT 120)
