# tether_fw: controller library (pure controller, rate loop, reactive CAN node, lockstep driver,
# reporter, telemetry writer, the tether-fw / tether-cmd applications); tether-fw and tether-cmd are thin mains over it.
add_library(tether_fw STATIC
  controller.cpp
  rate_loop.cpp
  fw_node.cpp
  lockstep.cpp
  reporter.cpp
  telemetry.cpp
  state_file.cpp
  estimator.cpp
  fdi.cpp
  fw_app.cpp
  cmd_app.cpp
)
target_link_libraries(tether_fw PUBLIC tether_warnings tether_common tether_can_codec tether_can_bus
  spdlog::spdlog CLI11::CLI11 Threads::Threads)

add_executable(tether-fw main_fw.cpp)
target_link_libraries(tether-fw PRIVATE tether_fw)
add_executable(tether-cmd main_cmd.cpp)
target_link_libraries(tether-cmd PRIVATE tether_fw)
