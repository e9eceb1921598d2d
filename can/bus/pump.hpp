#pragma once
// tether::can::BusPump -- the one loop body that moves frames between a Bus and a reactive node
// (frames in, an outbox out). Every program's main() owns one pump; nodes never see the Bus.
//
//   BusPump pump(*bus, &log);                           // log: optional FrameLog (candump -l)
//   pump.receive(wait_ns, [&](const RxFrame& rx) { node.on_frame(rx.frame, now_ns()); });
//   pump.send(node.outbox(), realtime_ns()); node.outbox().clear();
//
// Contract:
//  * receive(wait_ns, on_frame, max_burst): waits at most wait_ns for the first frame (0 polls,
//    < 0 waits without limit), then takes further frames without waiting until none is pending
//    or max_burst frames were handed over. Each frame is logged (with its receive timestamp)
//    before on_frame(rx) is called. Returns the status of the last Bus::receive(): Timeout when
//    the queue is empty, Ok when the burst limit stopped it, Closed or Error (counted in
//    rx_errors; Bus::last_error() says why).
//  * send(frames, realtime_ns): sends every frame in order (in batches: Bus::send_batch) (a failed send does not stop the
//    rest), logs each one with realtime_ns, counts failures in tx_failed and returns how many
//    were not sent. last_tx_status() is the status of the last failed send (Ok if none failed).
//  * No clock, no allocation, no exception: the caller passes time and owns the buffers.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

#include "can/bus/bus.hpp"

namespace tether::can {

// Where a pump logs the frames it moves, e.g. a candump -l writer.
class FrameLog {
 public:
  virtual ~FrameLog() = default;
  virtual void log(int64_t realtime_ns, const ::can_frame& f) = 0;
};

struct PumpCounters {
  uint64_t rx_frames = 0;
  uint64_t tx_frames = 0;
  uint64_t tx_failed = 0;
  uint64_t rx_errors = 0;  // receive() ended with Closed or Error
};

class BusPump {
 public:
  explicit BusPump(Bus& bus, FrameLog* log = nullptr) : bus_(bus), log_(log) {}

  // Frames move in batches of up to kBatch (Bus::receive_batch / send_batch: one recvmmsg and
  // one sendmmsg per peer on the unix bus); frames are handed over and logged in order.
  static constexpr std::size_t kBatch = 32;

  template <class OnFrame>
  BusStatus receive(int64_t wait_ns, OnFrame&& on_frame,
                    std::size_t max_burst = std::numeric_limits<std::size_t>::max()) {
    RxFrame buf[kBatch];
    int64_t timeout = wait_ns;
    std::size_t taken = 0;
    while (taken < max_burst) {
      const std::size_t want = std::min(kBatch, max_burst - taken);
      std::size_t n = 0;
      const BusStatus s = bus_.receive_batch(std::span<RxFrame>(buf, want), n, timeout);
      for (std::size_t i = 0; i < n; ++i) {
        ++c_.rx_frames;
        if (log_ != nullptr) log_->log(buf[i].timestamp_ns, buf[i].frame);
        on_frame(static_cast<const RxFrame&>(buf[i]));
      }
      taken += n;
      if (s != BusStatus::Ok) {
        if (s == BusStatus::Closed || s == BusStatus::Error) ++c_.rx_errors;
        return s;
      }
      timeout = 0;
    }
    return BusStatus::Ok;
  }

  std::size_t send(std::span<const ::can_frame> frames, int64_t realtime_ns);
  BusStatus last_tx_status() const { return last_tx_status_; }

  const PumpCounters& counters() const { return c_; }
  Bus& bus() { return bus_; }

 private:
  Bus& bus_;
  FrameLog* log_;
  PumpCounters c_{};
  BusStatus last_tx_status_ = BusStatus::Ok;
};

}  // namespace tether::can
