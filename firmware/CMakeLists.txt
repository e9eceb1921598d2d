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

# Speed (bench/mc, scripts/bench-mc.sh): every Controller::step default-initialises its
# 136-byte ControllerOutput, which GCC's generic tuning emits as `rep stos` (a start-up cost of
# tens of cycles, about half of step's own time in perf); unrolled stores for block sets up to
# 256 bytes in this file instead. Code generation only: the results are the same bit for bit.
# GCC's x86 option only (the fuzz build is clang).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|i[3-6]86")
  set_source_files_properties(controller.cpp PROPERTIES COMPILE_OPTIONS
    "-mmemset-strategy=unrolled_loop:256:noalign,libcall:-1:noalign")
endif()
