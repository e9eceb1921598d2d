// Two-port gateway: frames received on bus A go through the Impairer towards bus B and back.
//
// Contract:
//  - pump(now_ns) reads every frame currently waiting on both buses (non-blocking), submits
//    each to the impairer in its direction, then sends every frame that is due at now_ns.
//    It never blocks and never reads a clock: main() passes CLOCK_MONOTONIC, tests any time.
//  - A send that fails (TxQueueFull, Error, Closed) is counted in send_failed[dir]; the frame
//    is lost (a real gateway's full transmit queue loses it too).
//  - Every SensorTime frame (0x112) received, in either direction, goes (after it is
//    submitted) to the gateway's SimClock (can/gw/sim_clock.hpp: valid CRC, bounded forward
//    jumps), and each one the clock accepts gives the clock's time to
//    Impairer::observe_sim_time(), so that rule windows (from_s/to_s) and scheduled frames
//    follow simulation time. A far-future forgery is Suspect there and moves nothing.
//  - Error frames are not forwarded (they belong to one physical bus).
//  - A Gateway holds references: both buses and the impairer outlive it.
#pragma once

#include <cstdint>
#include <vector>

#include "can/bus/bus.hpp"
#include "can/gw/impair.hpp"
#include "can/gw/sim_clock.hpp"

namespace tether::can::gw {

struct GatewayCounters {
  uint64_t send_failed[2] = {0, 0};
  uint64_t receive_errors[2] = {0, 0};
  uint64_t error_frames_not_forwarded = 0;
};

class Gateway {
 public:
  Gateway(Bus& a, Bus& b, Impairer& imp) : a_(a), b_(b), imp_(imp) {}
  size_t pump(int64_t now_ns);           // frames sent on either bus
  const GatewayCounters& counters() const { return c_; }
  const SimClock& sim_clock() const { return clock_; }

 private:
  void drain(Bus& from, Dir d, int64_t now_ns);
  Bus& a_;
  Bus& b_;
  Impairer& imp_;
  GatewayCounters c_;
  SimClock clock_;
  std::vector<OutFrame> due_;
};

}  // namespace tether::can::gw
