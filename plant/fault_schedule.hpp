// Fault schedule: faults applied at given plant (simulation) times, deterministic, pure (no
// clock, no sockets). tether-plant takes it as `--fault KIND[:VALUE]@START_S[+DURATION_S]`
// (repeatable) so that a lockstep rig run gets the same faults, at the same simulation times,
// as the offline Monte Carlo run (mc/run.cpp) that drew them.
//
// Syntax: KIND is a fault-injection kind as tether-fault names it (can::kFaultKinds: stuck,
// hold, bias, noise, nan, range, dropout, res-stuck, res-open, drift; not "all"); VALUE (in the
// kind's unit, rad, ohm or rad/s, as FaultInject::value) is required by the kinds that take one
// and refused by the others; START_S >= 0 is the simulation time of onset; DURATION_S >= 0 the
// time it lasts (absent or 0: to the end of the run). Numbers are finite decimals
// (parse_finite_double; "1e+3" is a number, the '+' of an exponent does not start a duration).
//   --fault dropout@21600+600      sensor dropout from t = 6 h for 600 s
//   --fault stuck:-0.5@3600        sensor stuck at -0.5 rad from t = 1 h to the end
//   --fault res-stuck:300@7200+60  resistor stuck at 300 ohm for a minute
// Values are checked as the plant checks a FaultInject's (fault_value_valid, the one rule for
// both): stuck and bias |v| <= pi rad, noise in [0, 1] rad, range finite, drift |v| <= 1e-2
// rad/s, res-stuck in [0, actuator.res_u_max_ohm].
//
// Contracts
//  - parse_fault_spec(text, res_u_max_ohm, f, err): true and f filled, or false with ONE line in
//    err naming the text and what is wrong (never throws).
//  - format_fault_spec(f) is parsed back by parse_fault_spec to f bit for bit (%.17g numbers;
//    the value only for kinds that take one, the duration only when > 0).
//  - FaultSchedule::apply_due(t_s, apply) calls apply(entry) once for every entry not yet
//    applied whose start_s <= t_s + kFaultStartTolerance_s, in the order the entries were given
//    (a later entry of the same group, sensor or actuator, replaces an earlier one applied at
//    the same time), and never again for that entry. This is mc/run.cpp's rule for the offline
//    run's faults (applied at the start of the control step whose time reaches them, before
//    the sensor is read), so the same list at the same plant times gives the same faults.
//    The caller (PlantNode) applies the due entries at each sample instant, before the reading:
//    in lockstep that is each step's end (as offline); in real time an onset between two
//    sensor instants acts at the next instant.
#pragma once

#include <cmath>
#include <cstddef>
#include <numbers>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "can/codec/messages.hpp"

namespace tether::plant {

inline constexpr double kFaultStartTolerance_s = 1e-9;

struct ScheduledFault {
  can::FaultKind kind = can::FaultKind::SensorDropout;
  double value = 0.0;       // in the kind's unit (can::kFaultKinds); 0 for kinds without one
  double start_s = 0.0;     // simulation time of onset, s
  double duration_s = 0.0;  // s; 0 = to the end of the run
};

// The kind's table entry (name, unit; nullptr for a byte outside the enumeration) and whether it
// takes a value (FaultInject::value means something for it): can/codec/messages.hpp's lookups.
using can::fault_kind_info;
using can::fault_takes_value;
// The plant's value check for an enabled fault of kind k (FaultInject and the schedule alike):
// false for kind All and for values outside the ranges in the header.
inline bool fault_value_valid(can::FaultKind k, double v, double res_u_max_ohm) {
  using can::FaultKind;
  const bool finite = std::isfinite(v);
  switch (k) {
    case FaultKind::All: return false;  // "enable all" means nothing
    case FaultKind::SensorStuckAt:
    case FaultKind::SensorBiasStep: return finite && std::abs(v) <= std::numbers::pi;
    case FaultKind::SensorNoiseBurst: return finite && v >= 0.0 && v <= 1.0;
    case FaultKind::SensorOutOfRange: return finite;
    case FaultKind::SensorDrift: return finite && std::abs(v) <= 1e-2;  // rad/s
    case FaultKind::ActuatorStuckAt: return finite && v >= 0.0 && v <= res_u_max_ohm;
    case FaultKind::SensorStuckHold:
    case FaultKind::SensorNaN:
    case FaultKind::SensorDropout:
    case FaultKind::ActuatorStuckOpen: return true;  // no value
  }
  return false;
}
// The allowed range of a kind's value, for messages ("|value| <= pi rad", ...); "" without one.
std::string fault_value_rule(can::FaultKind k);

bool parse_fault_spec(std::string_view text, double res_u_max_ohm, ScheduledFault& f, std::string& err);
std::string format_fault_spec(const ScheduledFault& f);

class FaultSchedule {
 public:
  FaultSchedule() = default;
  explicit FaultSchedule(std::vector<ScheduledFault> entries)
      : entries_(std::move(entries)), applied_(entries_.size(), false), pending_(entries_.size()) {}

  template <class Apply>
  void apply_due(double t_s, Apply&& apply) {
    if (pending_ == 0) return;
    for (std::size_t i = 0; i < entries_.size(); ++i) {
      if (applied_[i] || entries_[i].start_s > t_s + kFaultStartTolerance_s) continue;
      applied_[i] = true;
      --pending_;
      apply(entries_[i]);
    }
  }
  const std::vector<ScheduledFault>& entries() const { return entries_; }
  std::size_t applied() const { return entries_.size() - pending_; }
  std::size_t pending() const { return pending_; }

 private:
  std::vector<ScheduledFault> entries_;
  std::vector<bool> applied_;
  std::size_t pending_ = 0;
};

}  // namespace tether::plant
