add_library(tether_mc STATIC campaign.cpp run.cpp summary.cpp plot.cpp app.cpp)
target_link_libraries(tether_mc PUBLIC tether_common tether_plant tether_fw tether_can_codec
  tether_warnings tomlplusplus::tomlplusplus CLI11::CLI11 Threads::Threads)

add_executable(tether-mc main.cpp)
target_link_libraries(tether-mc PRIVATE tether_mc)
