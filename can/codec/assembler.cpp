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
  return {ControllerStatus{r.mode, r.target_rad, r.saturation, r.cycle_counter, r.fault_flags},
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

}  // namespace tether::can
