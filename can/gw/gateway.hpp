// Two-port gateway: frames received on bus A go through the Impairer towards bus B and back.
//
// Contract:
//  - pump(now_ns) reads every frame currently waiting on both buses (non-blocking), submits
//    each to the impairer in its direction, then sends every frame that is due at now_ns.
//    It never blocks and never reads a clock: main() passes CLOCK_MONOTONIC, tests any time.
//  - Frames are read with Bus::receive_batch (at most kMaxDrainFrames per bus and call). The
//    frames due at now_ns are sent with Bus::send_batch: each run of consecutive frames of one
//    direction (at most kForwardBatch) as one batch, in the order pop_due() returns them, so
//    that a burst the controller sent as one datagram reaches the plant as one datagram (on the
//    unix bus), not one per frame. Batching changes nothing the impairer does: every rule acts
//    on each frame when it is submitted, and a frame a rule delays leaves with the frames due
//    at its own due time. tx_batches[dir] counts the batches.
//  - A send that fails (TxQueueFull, Error, Closed) is counted in send_failed[dir]; the frame
//    is lost (a real gateway's full transmit queue loses it too). A unix-bus peer whose queue
//    is full is not a failed send: the bus keeps the frames for it with their send times and
//    delivers them when it reads again (can/bus/unix_bus.hpp, "Retention"): every pump()
//    first calls flush_tx() on both buses, and the caller pumps at least every millisecond
//    while retained() > 0.
//  - retained(): frames the two buses keep for full receivers (Bus::tx_kept).
//  - Every SensorTime frame (0x112) received, in either direction, goes (after it is
//    submitted) to the gateway's SimClock (can/gw/sim_clock.hpp: valid CRC, bounded forward
//    jumps), and each one the clock accepts gives the clock's time to
//    Impairer::observe_sim_time(), so that rule windows (from_s/to_s) and scheduled frames
//    follow simulation time. A far-future forgery is Suspect there and moves nothing.
//  - Error frames are not forwarded (they belong to one physical bus).
//  - A Gateway holds references: both buses and the impairer outlive it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "can/bus/bus.hpp"
#include "can/gw/impair.hpp"
#include "can/gw/sim_clock.hpp"

namespace tether::can::gw {

struct GatewayCounters {
  uint64_t send_failed[2] = {0, 0};
  uint64_t receive_errors[2] = {0, 0};
  uint64_t error_frames_not_forwarded = 0;
  uint64_t tx_batches[2] = {0, 0};  // send_batch calls per direction
};

class Gateway {
 public:
  Gateway(Bus& a, Bus& b, Impairer& imp) : a_(a), b_(b), imp_(imp) {}
  static constexpr std::size_t kForwardBatch = 32;     // frames per send_batch / receive_batch
  static constexpr std::size_t kMaxDrainFrames = 256;  // frames read per bus per pump()
  size_t pump(int64_t now_ns);           // frames sent on either bus
  const GatewayCounters& counters() const { return c_; }
  std::size_t retained() const { return a_.tx_kept() + b_.tx_kept(); }
  const SimClock& sim_clock() const { return clock_; }

 private:
  void drain(Bus& from, Dir d, int64_t now_ns);
  void forward(Bus& to, Dir d, const ::can_frame* frames, std::size_t m, std::size_t& sent);
  Bus& a_;
  Bus& b_;
  Impairer& imp_;
  GatewayCounters c_;
  SimClock clock_;
  std::vector<OutFrame> due_;
};

}  // namespace tether::can::gw
