#include "can/codec/assembler.hpp"

namespace tether::can {

SensorFrames split(const SensorState& s) {
  return {SensorAngle{s.sample_counter, s.theta_rad}, SensorRate{s.sample_counter, s.rate_rad_s},
          SensorTime{s.sample_counter, s.sim_time_s}};
}
TelemetryFrames split(const PlantTelemetry& t) {
  return {PlantElectrical{t.sample_counter, t.current_A, t.emf_V, t.setpoint_lost, t.open_circuit, t.fault_active,
                          t.res_clamped},
          PlantActuator{t.sample_counter, t.res_applied_ohm, t.power_W}};
}
ReportFrames split(const ControllerReport& r) {
  return {ControllerStatus{r.mode, r.target_rad, r.saturation, r.cycle_counter, r.fault_flags, r.law},
          ControllerResistance{r.cycle_counter, r.res_u_cmd_ohm, r.res_u_unclamped_ohm},
          ControllerLoop{r.cycle_counter, r.cycle_slips, r.worst_exec_us}};
}

namespace {
template <class State, class Tracker, class Counter>
bool finish(Tracker& t, unsigned part, Counter c, State& partial, State& done) {
  if (!t.arrive(part, c)) return false;
  done = partial;
  return true;
}
}  // namespace

// Each add() first notes the part (which may discard a stale partial sample), then fills it in.
bool SensorAssembler::add(const SensorAngle& m) {
  part_.sample_counter = m.sample_counter;
  part_.theta_rad = m.theta_rad;
  return finish(t_, 0, m.sample_counter, part_, done_);
}
bool SensorAssembler::add(const SensorRate& m) {
  part_.sample_counter = m.sample_counter;
  part_.rate_rad_s = m.rate_rad_s;
  return finish(t_, 1, m.sample_counter, part_, done_);
}
bool SensorAssembler::add(const SensorTime& m) {
  part_.sample_counter = m.sample_counter;
  part_.sim_time_s = m.sim_time_s;
  return finish(t_, 2, m.sample_counter, part_, done_);
}

bool TelemetryAssembler::add(const PlantElectrical& m) {
  part_.sample_counter = m.sample_counter;
  part_.current_A = m.current_A;
  part_.emf_V = m.emf_V;
  part_.setpoint_lost = m.setpoint_lost;
  part_.open_circuit = m.open_circuit;
  part_.fault_active = m.fault_active;
  part_.res_clamped = m.res_clamped;
  return finish(t_, 0, m.sample_counter, part_, done_);
}
bool TelemetryAssembler::add(const PlantActuator& m) {
  part_.sample_counter = m.sample_counter;
  part_.res_applied_ohm = m.res_applied_ohm;
  part_.power_W = m.power_W;
  return finish(t_, 1, m.sample_counter, part_, done_);
}

bool ReportAssembler::add(const ControllerStatus& m) {
  part_.cycle_counter = m.cycle_counter;
  part_.mode = m.mode;
  part_.target_rad = m.target_rad;
  part_.saturation = m.saturation;
  part_.fault_flags = m.fault_flags;
  part_.law = m.law;
  return finish(t_, 0, m.cycle_counter, part_, done_);
}
bool ReportAssembler::add(const ControllerResistance& m) {
  part_.cycle_counter = m.cycle_counter;
  part_.res_u_cmd_ohm = m.res_u_cmd_ohm;
  part_.res_u_unclamped_ohm = m.res_u_unclamped_ohm;
  return finish(t_, 1, m.cycle_counter, part_, done_);
}
bool ReportAssembler::add(const ControllerLoop& m) {
  part_.cycle_counter = m.cycle_counter;
  part_.cycle_slips = m.cycle_slips;
  part_.worst_exec_us = m.worst_exec_us;
  return finish(t_, 2, m.cycle_counter, part_, done_);
}

SensorJoiner::Slot& SensorJoiner::slot_for(uint16_t counter) {
  for (Slot& p : slots_) {
    if (p.used && p.s.sample_counter == counter) return p;
  }
  Slot* victim = &slots_[0];
  for (Slot& p : slots_) {
    if (!p.used) {
      victim = &p;
      break;
    }
    if (p.age < victim->age) victim = &p;
  }
  if (victim->used) ++c_.incomplete;
  *victim = Slot{};
  victim->used = true;
  victim->s.sample_counter = counter;
  return *victim;
}

SensorJoiner::Result SensorJoiner::part(uint16_t counter, unsigned which, double value) {
  constexpr uint8_t kAllParts = 0x7;
  Slot& p = slot_for(counter);
  p.age = ++arrival_;
  if (which == 0) p.s.theta_rad = value;
  if (which == 1) p.s.rate_rad_s = value;
  if (which == 2) p.s.sim_time_s = value;
  p.have = static_cast<uint8_t>(p.have | (1u << which));
  if (p.have != kAllParts) return Result::Partial;

  p.used = false;
  ++c_.complete;
  if (delivered_any_ && counter == newest_.sample_counter) {
    ++c_.republished;
    return Result::Republished;
  }
  // Partial samples with an older counter can no longer become the newest: drop them.
  for (Slot& q : slots_) {
    if (q.used && static_cast<int16_t>(static_cast<uint16_t>(q.s.sample_counter - counter)) < 0) {
      q.used = false;
      ++c_.incomplete;
    }
  }
  if (pending_) ++c_.superseded;
  pending_ = true;
  delivered_any_ = true;
  newest_ = p.s;
  return Result::New;
}

bool SensorJoiner::take(SensorState& out) {
  if (!pending_) return false;
  out = newest_;
  pending_ = false;
  return true;
}

}  // namespace tether::can
