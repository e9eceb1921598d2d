// Samples that span several frames (SensorState, PlantTelemetry, ControllerReport in
// messages.hpp) are joined on the receiver by their shared counter. A join completes when every part with the same counter has arrived; a
// part with another counter before completion discards the partial sample (counted).
#pragma once

#include <array>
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
