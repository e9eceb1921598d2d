#pragma once
// tether::plant::BacklogGate -- whether a pass of tether-plant's real-time loop runs the clock
// duties (PlantNode::tick) after reading frames, when those frames may be a backlog from the past.
//
// A plant process that was stopped (SIGSTOP) receives on resume what queued for it, each frame
// with its original time (the kernel's receive timestamp, or a unix-bus sender's retained send
// time: can/bus/unix_bus.hpp, "Retention"). PlantNode::on_frame(f, wall, rx_wall) integrates up
// to each frame's time; a tick would integrate to now on the last setpoint read and publish a
// sample. Contract (times in ns on one monotonic clock, t = the pass's time):
//  * A pass whose last frame arrived more than lag_ns before t is a backlog pass: no tick (so no
//    sample of the past interval is published), and the gate waits until t + grace_ns for more.
//  * While it waits, a pass without frames before that time does not tick either; wait_ns()
//    shortens the loop's receive wait to that time. A pass with a frame of the present (arrived
//    within lag_ns), or the first pass at or after the wait's end, ticks and ends the wait.
//  * Otherwise every pass ticks, as before. lag_ns = kLagSamples sensor periods of wall time,
//    grace_ns = min(lag_ns, kMaxGraceNs); time_scale <= 0 (lockstep) never gates.
//  * Pure: no clock, no I/O.
#include <algorithm>
#include <cstdint>
#include <limits>

namespace tether::plant {

class BacklogGate {
 public:
  static constexpr double kLagSamples = 3.0;
  static constexpr int64_t kMaxGraceNs = 20'000'000;  // tether-gw re-sends what it kept within 1 ms

  BacklogGate(double sensor_period_s, double time_scale) {
    if (time_scale > 0.0 && sensor_period_s > 0.0) {
      lag_ns_ = static_cast<int64_t>(kLagSamples * sensor_period_s / time_scale * 1e9);
      grace_ns_ = std::min(lag_ns_, kMaxGraceNs);
    }
  }
  // The loop's receive wait: deadline_wait_ns, or less while waiting for the rest of a backlog.
  int64_t wait_ns(int64_t now_ns, int64_t deadline_wait_ns) const {
    if (until_ns_ == 0) return deadline_wait_ns;
    return std::clamp<int64_t>(until_ns_ - now_ns, 0, deadline_wait_ns);
  }
  // After a receive pass at t_ns: had_frames, and the last frame's arrival time. True: tick.
  bool may_tick(int64_t t_ns, bool had_frames, int64_t last_arrival_ns) {
    if (had_frames && t_ns - last_arrival_ns > lag_ns_) {
      ++backlog_passes_;
      until_ns_ = t_ns + grace_ns_;
      return false;
    }
    if (had_frames || t_ns >= until_ns_) until_ns_ = 0;
    return until_ns_ == 0;
  }
  uint64_t backlog_passes() const { return backlog_passes_; }
  int64_t lag_ns() const { return lag_ns_; }
  int64_t grace_ns() const { return grace_ns_; }

 private:
  int64_t lag_ns_ = std::numeric_limits<int64_t>::max();
  int64_t grace_ns_ = 0;
  int64_t until_ns_ = 0;
  uint64_t backlog_passes_ = 0;
};

}  // namespace tether::plant
