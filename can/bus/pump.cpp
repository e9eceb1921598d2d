#include "can/bus/pump.hpp"

namespace tether::can {

std::size_t BusPump::send(std::span<const ::can_frame> frames, int64_t realtime_ns) {
  std::size_t failed = 0;
  for (const ::can_frame& f : frames) {
    const BusStatus s = bus_.send(f);
    if (log_ != nullptr) log_->log(realtime_ns, f);
    if (s == BusStatus::Ok) {
      ++c_.tx_frames;
    } else {
      ++c_.tx_failed;
      ++failed;
      last_tx_status_ = s;
    }
  }
  return failed;
}

}  // namespace tether::can
