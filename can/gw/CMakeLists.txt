# Gateway and fault tools. tether_can_gw: the pure impairment logic (no sockets, no clock).
add_library(tether_can_gw STATIC impair.cpp)
target_link_libraries(tether_can_gw PUBLIC tether_warnings)
