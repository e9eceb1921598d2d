# tether-sim: the offline simulator (no CAN). Library tether_sim + thin main.

# common/config.cpp (part of tether_common) parses TOML with toml++.
target_link_libraries(tether_common PUBLIC tomlplusplus::tomlplusplus)

add_library(tether_sim STATIC cli.cpp)
target_link_libraries(tether_sim PUBLIC tether_common tether_warnings PRIVATE CLI11::CLI11)

add_executable(tether-sim main.cpp)
target_link_libraries(tether-sim PRIVATE tether_sim)
