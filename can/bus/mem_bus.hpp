#pragma once
// In-process bus "mem:NAME": every Bus opened with the same NAME in this process receives the
// frames the others send (not its own), like nodes on one vcan. Thread-safe across Bus objects.
// Each receiver has a bounded queue (queue_capacity frames); a frame arriving at a full queue
// is dropped and counted in that receiver's rx_dropped. Filters are applied when a frame is
// queued (filtered frames never occupy the queue). poll_fd() is an eventfd that is readable
// while the queue is not empty.
#include <cstddef>
#include <string_view>

#include "can/bus/bus.hpp"

namespace tether::can {

struct MemBusOptions {
  std::size_t queue_capacity = 4096;  // frames per receiver, >= 1
};

OpenResult open_mem_bus(std::string_view name, const MemBusOptions& opt = {});

}  // namespace tether::can
