#include "can/gw/gateway.hpp"

#include "can/codec/messages.hpp"

namespace tether::can::gw {

void Gateway::drain(Bus& from, Dir d, int64_t now_ns) {
  // Bounded per call so that a babbling bus cannot starve the other direction.
  RxFrame buf[kForwardBatch];
  std::size_t taken = 0;
  while (taken < kMaxDrainFrames) {
    std::size_t n = 0;
    const BusStatus s = from.receive_batch(std::span<RxFrame>(buf, kForwardBatch), n, 0);
    taken += n;
    for (std::size_t i = 0; i < n; ++i) {
      const RxFrame& rx = buf[i];
      if (rx.frame.can_id & CAN_ERR_FLAG) {
        ++c_.error_frames_not_forwarded;
        continue;
      }
      imp_.submit(rx.frame, d, now_ns);
      const SimClock::Seen seen = clock_.observe(rx.frame);
      if (seen != SimClock::Seen::Other && seen != SimClock::Seen::Rejected && clock_.sim_time_s())
        imp_.observe_sim_time(*clock_.sim_time_s(), now_ns);
    }
    if (s == BusStatus::Timeout) return;
    if (s != BusStatus::Ok) {
      ++c_.receive_errors[static_cast<int>(d)];
      return;
    }
  }
}

void Gateway::forward(Bus& to, Dir d, const ::can_frame* frames, std::size_t m, std::size_t& sent) {
  BusStatus status[kForwardBatch];
  to.send_batch(std::span<const ::can_frame>(frames, m), std::span<BusStatus>(status, m));
  ++c_.tx_batches[static_cast<int>(d)];
  for (std::size_t i = 0; i < m; ++i) {
    if (status[i] == BusStatus::Ok) {
      ++sent;
    } else {
      ++c_.send_failed[static_cast<int>(d)];
    }
  }
}

size_t Gateway::pump(int64_t now_ns) {
  a_.flush_tx();  // what a full receiver refused before goes first (no-op when nothing is kept)
  b_.flush_tx();
  drain(a_, Dir::AtoB, now_ns);
  drain(b_, Dir::BtoA, now_ns);
  due_.clear();
  imp_.pop_due(now_ns, due_);
  // The frames due now leave as one batch per direction (runs of one direction, in order, at
  // most kForwardBatch frames each): the impairer has already acted on each frame alone.
  size_t sent = 0;
  ::can_frame run[kForwardBatch];
  std::size_t m = 0;
  Dir run_dir = Dir::AtoB;
  for (const auto& o : due_) {
    if (m > 0 && (o.dir != run_dir || m == kForwardBatch)) {
      forward(run_dir == Dir::AtoB ? b_ : a_, run_dir, run, m, sent);
      m = 0;
    }
    run_dir = o.dir;
    run[m++] = o.frame;
  }
  if (m > 0) forward(run_dir == Dir::AtoB ? b_ : a_, run_dir, run, m, sent);
  return sent;
}

}  // namespace tether::can::gw
