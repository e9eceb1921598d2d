#include "can/bus/unix_bus.hpp"
namespace tether::can {
OpenResult open_unix_bus(std::string_view name) {
  OpenResult r;
  r.error = "unix bus '" + std::string(name) + "' not built yet (work in progress)";
  return r;
}
}  // namespace tether::can
