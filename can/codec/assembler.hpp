// Samples that span several frames (SensorState, PlantTelemetry, ControllerReport in
// messages.hpp) are joined on the receiver by their shared counter.
//
// SensorAssembler, TelemetryAssembler, ReportAssembler: one partial sample. A join completes
// when every part with the same counter has arrived; a part with another counter before
// completion discards the partial sample (counted).
//
// SensorJoiner: the reorder-tolerant sensor join a controller needs (parts of consecutive
// samples may interleave on the bus, a lockstep plant re-publishes its current sample):
//  - up to kSlots partial samples, keyed by sample_counter; a part of a new counter takes a free
//    slot, else evicts the slot whose last part is oldest (counted incomplete);
//  - a complete sample frees its slot (counted complete); when its counter equals the one
//    delivered last it is a re-publication (counted, not delivered again); otherwise partial
//    samples with an older counter (16-bit serial arithmetic) are dropped (counted incomplete),
//    and the sample becomes pending, superseding a pending one not yet taken (counted);
//  - take() hands the pending sample over once.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "can/codec/messages.hpp"

namespace tether::can {

// Tracks which of N parts of the sample with counter `counter` have arrived.
template <unsigned N, class Counter> class PartTracker {
 public:
  // Part `part` of sample `counter` arrived; true when the sample is now complete.
  bool arrive(unsigned part, Counter counter) {
    if (mask_ != 0 && counter != counter_) ++incomplete_;
    if (mask_ == 0 || counter != counter_) mask_ = 0;
    counter_ = counter;
    mask_ |= 1u << part;
    if (mask_ != (1u << N) - 1u) return false;
    mask_ = 0;
    ++complete_;
    return true;
  }
  uint64_t complete() const { return complete_; }
  uint64_t incomplete() const { return incomplete_; }  // partial samples discarded

 private:
  unsigned mask_ = 0;
  Counter counter_{};
  uint64_t complete_ = 0, incomplete_ = 0;
};

class SensorAssembler {
 public:
  bool add(const SensorAngle& m);  // true: sample() holds a complete new sample
  bool add(const SensorRate& m);
  bool add(const SensorTime& m);
  const SensorState& sample() const { return done_; }
  const PartTracker<3, uint16_t>& tracker() const { return t_; }

 private:
  SensorState part_{}, done_{};
  PartTracker<3, uint16_t> t_;
};

class SensorJoiner {
 public:
  static constexpr std::size_t kSlots = 4;
  enum class Result : uint8_t { Partial, Republished, New };
  struct Counters {
    uint64_t complete = 0;     // every completed sample, re-publications included
    uint64_t republished = 0;  // same counter as the last delivered sample
    uint64_t superseded = 0;   // pending, replaced by a newer one before take()
    uint64_t incomplete = 0;   // partial samples evicted or dropped as older
  };

  Result add(const SensorAngle& m) { return part(m.sample_counter, 0, m.theta_rad); }
  Result add(const SensorRate& m) { return part(m.sample_counter, 1, m.rate_rad_s); }
  Result add(const SensorTime& m) { return part(m.sample_counter, 2, m.sim_time_s); }

  bool pending() const { return pending_; }
  // The pending sample, once: true and `out` written, or false (nothing pending).
  bool take(SensorState& out);
  // The newest delivered sample (taken or not); valid once delivered_any().
  const SensorState& newest() const { return newest_; }
  bool delivered_any() const { return delivered_any_; }
  const Counters& counters() const { return c_; }

 private:
  struct Slot {
    bool used = false;
    uint8_t have = 0;  // bit 0 angle, 1 rate, 2 time
    uint64_t age = 0;  // arrival number of its newest part
    SensorState s{};
  };
  Result part(uint16_t counter, unsigned which, double value);
  Slot& slot_for(uint16_t counter);

  std::array<Slot, kSlots> slots_{};
  uint64_t arrival_ = 0;
  bool pending_ = false;
  bool delivered_any_ = false;
  SensorState newest_{};
  Counters c_{};
};

class TelemetryAssembler {
 public:
  bool add(const PlantElectrical& m);
  bool add(const PlantActuator& m);
  const PlantTelemetry& sample() const { return done_; }
  const PartTracker<2, uint8_t>& tracker() const { return t_; }

 private:
  PlantTelemetry part_{}, done_{};
  PartTracker<2, uint8_t> t_;
};

class ReportAssembler {
 public:
  bool add(const ControllerStatus& m);
  bool add(const ControllerResistance& m);
  bool add(const ControllerLoop& m);
  const ControllerReport& sample() const { return done_; }
  const PartTracker<3, uint8_t>& tracker() const { return t_; }

 private:
  ControllerReport part_{}, done_{};
  PartTracker<3, uint8_t> t_;
};

}  // namespace tether::can
