# tether_can_bus: the Bus interface and its backends (SocketCAN, unix:, mem:), candump logs.
add_library(tether_can_bus STATIC
  bus.cpp
  mem_bus.cpp
  unix_bus.cpp
  socketcan_bus.cpp
  candump_log.cpp
  pump.cpp
)
target_link_libraries(tether_can_bus PUBLIC tether_warnings PRIVATE Threads::Threads)
