#pragma once
// Multi-process AF_UNIX datagram bus "unix:NAME".
#include <string_view>

#include "can/bus/bus.hpp"

namespace tether::can {
OpenResult open_unix_bus(std::string_view name);
}
