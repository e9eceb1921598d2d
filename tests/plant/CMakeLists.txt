add_executable(plant_test plant_test.cpp)
target_link_libraries(plant_test PRIVATE tether_plant GTest::gtest_main)
gtest_discover_tests(plant_test DISCOVERY_TIMEOUT 30)

if(TARGET tether-plant AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/plant_node_test.cpp)
  add_executable(plant_node_test plant_node_test.cpp)
  target_link_libraries(plant_node_test PRIVATE tether_plant GTest::gtest_main)
  gtest_discover_tests(plant_node_test DISCOVERY_TIMEOUT 30)
endif()
