#include "can/bus/pump.hpp"

#include <algorithm>

namespace tether::can {

std::size_t BusPump::send(std::span<const ::can_frame> frames, int64_t realtime_ns) {
  std::size_t failed = 0;
  BusStatus status[kBatch];
  for (std::size_t at = 0; at < frames.size(); at += kBatch) {
    const std::span<const ::can_frame> chunk = frames.subspan(at, std::min(kBatch, frames.size() - at));
    bus_.send_batch(chunk, std::span<BusStatus>(status, chunk.size()));
    for (std::size_t i = 0; i < chunk.size(); ++i) {
      if (log_ != nullptr) log_->log(realtime_ns, chunk[i]);
      if (status[i] == BusStatus::Ok) {
        ++c_.tx_frames;
      } else {
        ++c_.tx_failed;
        ++failed;
        last_tx_status_ = status[i];
      }
    }
  }
  return failed;
}

}  // namespace tether::can
