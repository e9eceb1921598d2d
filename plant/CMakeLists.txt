# Plant emulator: pure library (tether_plant) + thin executable (tether-plant).
add_library(tether_plant STATIC plant.cpp)
target_link_libraries(tether_plant PUBLIC tether_common tether_warnings)

# The frame <-> plant mapping and the executable need the CAN layer.
if(TARGET tether_can_codec AND TARGET tether_can_bus AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/plant_node.cpp)
  target_sources(tether_plant PRIVATE plant_node.cpp fault_schedule.cpp)
  target_link_libraries(tether_plant PUBLIC tether_can_codec tether_can_bus)
  target_compile_definitions(tether_plant PUBLIC TETHER_PLANT_HAS_NODE=1)
  # File output of the program (background writer thread), apart from the pure library.
  add_library(tether_plant_io STATIC line_writer.cpp)
  target_link_libraries(tether_plant_io PUBLIC tether_can_bus tether_warnings Threads::Threads)
  add_executable(tether-plant main.cpp)
  target_link_libraries(tether-plant PRIVATE tether_plant tether_plant_io spdlog::spdlog CLI11::CLI11 Threads::Threads)
endif()
