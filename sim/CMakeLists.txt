# tether-sim: the offline simulator (no CAN). Library tether_sim + thin main.

# common/config.cpp (part of tether_common) parses TOML with toml++.
target_link_libraries(tether_common PUBLIC tomlplusplus::tomlplusplus)
