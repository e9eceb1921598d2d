#pragma once
// SocketCAN CAN_RAW backend (vcan0, can0, ...).
#include <string_view>

#include "can/bus/bus.hpp"

namespace tether::can {
OpenResult open_socketcan_bus(std::string_view ifname);
}
