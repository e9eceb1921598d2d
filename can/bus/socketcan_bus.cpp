#include "can/bus/socketcan_bus.hpp"
namespace tether::can {
OpenResult open_socketcan_bus(std::string_view ifname) {
  OpenResult r;
  r.error = "SocketCAN backend for '" + std::string(ifname) + "' not built yet (work in progress)";
  return r;
}
}  // namespace tether::can
