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
//  * send(frames, realtime_ns): sends every frame in order (a failed send does not stop the
//    rest), logs each one with realtime_ns, counts failures in tx_failed and returns how many
//    were not sent. last_tx_status() is the status of the last failed send (Ok if none failed).
//  * No clock, no allocation, no exception: the caller passes time and owns the buffers.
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

  template <class OnFrame>
  BusStatus receive(int64_t wait_ns, OnFrame&& on_frame,
                    std::size_t max_burst = std::numeric_limits<std::size_t>::max()) {
    RxFrame rx{};
    int64_t timeout = wait_ns;
    for (std::size_t n = 0; n < max_burst; ++n) {
      const BusStatus s = bus_.receive(rx, timeout);
      if (s != BusStatus::Ok) {
        if (s == BusStatus::Closed || s == BusStatus::Error) ++c_.rx_errors;
        return s;
      }
      ++c_.rx_frames;
      if (log_ != nullptr) log_->log(rx.timestamp_ns, rx.frame);
      on_frame(static_cast<const RxFrame&>(rx));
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
