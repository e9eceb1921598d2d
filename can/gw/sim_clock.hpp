// The newest simulation time seen on a bus, for tools that sit on one bus and must say when (in
// simulation time) they acted: the fault injectors of tether-canutil (spoof, replay, flood).
//
// Contract:
//  - Pure: no clock, no socket. observe() is given every received frame (any identifier).
//  - Only SensorTime (0x112, catalogue.hpp) counts. Each one is decoded with a FRESH E2E
//    receiver state, exactly as the gateway does (can/gw/gateway.cpp): the alive counter is not
//    checked (a tool that joins late has no history), but the CRC, the length, the classic-frame
//    form and the signal ranges are. A rejected frame (e.g. a corrupt CRC) is counted and
//    leaves the time unchanged.
//  - The time kept is the MAXIMUM accepted sim_time_s: an older sample (a replayed or reordered
//    frame) never moves it back. Unknown (std::nullopt) until the first accepted SensorTime.
//  - Forward moves are bounded, so that one CRC-valid frame far in the future (forged: the CRC
//    is no secret) does not move the time for good. The sample period is learned from two
//    accepted samples whose sample_counter differs by 1..kMaxJumpSamples (period = advance /
//    counter difference, the newest such pair wins). Once it is known, an advance of more than
//    kMaxJumpSamples periods is Suspect: counted, the time left unchanged, the frame kept as a
//    candidate. A later frame that continues the candidate (counter 1..kMaxJumpSamples on, a
//    later time at most kMaxJumpSamples periods on) confirms it and the time jumps to that
//    frame (a genuine jump: frames lost on a full receive queue, a restarted plant). Until the
//    period is known every advance is taken (a forgery among the first two samples is not
//    caught; two consecutive consistent forgeries are not caught either: only authenticated
//    frames close that, see docs/faults.md).
//  - The time is the sample time of the newest sensor sample the tool has received: a frame the
//    tool sends right after lands while that sample (or the next one) is being processed, so the
//    value is a lower bound of the injection sample, tight to one sample period.
#pragma once

#include <linux/can.h>

#include <cstdint>
#include <optional>
#include <string>

namespace tether::can::gw {

class SimClock {
 public:
  enum class Seen : uint8_t {
    Other,     // not a SensorTime frame: ignored
    Rejected,  // a SensorTime that did not decode (CRC, length, range, not classic)
    NotNewer,  // accepted, but not later than the time already known
    Newer,     // accepted and moved the time forward (or made it known)
    Suspect,   // accepted by the codec, but a jump beyond kMaxJumpSamples periods: time unchanged
  };
  static constexpr uint32_t kMaxJumpSamples = 30;
  Seen observe(const ::can_frame& f);
  std::optional<double> sim_time_s() const { return sim_time_s_; }
  uint64_t accepted() const { return accepted_; }
  uint64_t rejected() const { return rejected_; }
  uint64_t suspect() const { return suspect_; }
  std::optional<double> period_s() const { return period_s_; }

 private:
  struct Sample {
    double t_s;
    uint16_t counter;
  };
  // Counter difference b - a in 1..kMaxJumpSamples (mod 2^16), else 0.
  static uint32_t counter_step(uint16_t a, uint16_t b);
  std::optional<double> sim_time_s_;
  uint16_t counter_ = 0;
  std::optional<double> period_s_;
  std::optional<Sample> candidate_;
  uint64_t suspect_ = 0;
  uint64_t accepted_ = 0;
  uint64_t rejected_ = 0;
};

// "1234.567" (3 decimals, the signal's 1 ms resolution) or "unknown".
std::string format_sim_time(std::optional<double> t_s);

}  // namespace tether::can::gw
