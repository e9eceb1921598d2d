#include "can/gw/gateway.hpp"

#include "can/codec/messages.hpp"

namespace tether::can::gw {

void Gateway::drain(Bus& from, Dir d, int64_t now_ns) {
  // Bounded per call so that a babbling bus cannot starve the other direction.
  for (int i = 0; i < 256; ++i) {
    RxFrame rx{};
    const BusStatus s = from.receive(rx, 0);
    if (s == BusStatus::Timeout) return;
    if (s != BusStatus::Ok) {
      ++c_.receive_errors[static_cast<int>(d)];
      return;
    }
    if (rx.frame.can_id & CAN_ERR_FLAG) {
      ++c_.error_frames_not_forwarded;
      continue;
    }
    imp_.submit(rx.frame, d, now_ns);
    const SimClock::Seen seen = clock_.observe(rx.frame);
    if (seen != SimClock::Seen::Other && seen != SimClock::Seen::Rejected && clock_.sim_time_s())
      imp_.observe_sim_time(*clock_.sim_time_s(), now_ns);
  }
}

size_t Gateway::pump(int64_t now_ns) {
  drain(a_, Dir::AtoB, now_ns);
  drain(b_, Dir::BtoA, now_ns);
  due_.clear();
  imp_.pop_due(now_ns, due_);
  size_t sent = 0;
  for (const auto& o : due_) {
    Bus& to = o.dir == Dir::AtoB ? b_ : a_;
    if (to.send(o.frame) == BusStatus::Ok) {
      ++sent;
    } else {
      ++c_.send_failed[static_cast<int>(o.dir)];
    }
  }
  return sent;
}

}  // namespace tether::can::gw
