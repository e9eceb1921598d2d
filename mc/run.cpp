#include "mc/run.hpp"

#include <cmath>
#include <limits>

#include "can/codec/catalogue.hpp"
#include "can/codec/wire_value.hpp"
#include "common/config.hpp"
#include "common/physics.hpp"
#include "common/settle.hpp"
#include "firmware/controller.hpp"
#include "plant/plant.hpp"

namespace tether::mc {

namespace {

namespace cc = tether::can;
using cc::FrameId;
using cc::wire_value;  // bit for bit the codec's to_raw then from_raw (can/codec/wire_value.hpp)

bool angle_in_range(double theta) {
  const cc::SignalSpec& s = cc::frame_spec(cc::FrameId::SensorAngle).signals[1];
  return std::isfinite(theta) && theta >= s.min && theta <= s.max;
}

}  // namespace

RunResult run_offline(const Campaign& c, const RunSetup& s, Trajectory* trace) {
  RunResult r;
  r.index = s.index;
  r.seed = s.seed;
  r.values = s.values;
  r.from_deg = s.from_deg;
  r.from_rate_deg_s = s.from_rate_deg_s;
  for (const InjectedFault& f : s.faults) r.faults.emplace_back(f.spec->kind, f.t_s);
  const Params& p = s.p;
  const double target = deg_to_rad(p.controller.target_deg);
  ConfigError ce;
  if (!validate(p, ce)) {
    r.ok = false;
    r.reason = "dispersed parameters invalid: " + ce.message;
    r.final_theta_deg = r.from_deg;
    r.final_error_deg = std::abs(rad_to_deg(wrap_angle_rad(s.from_rad - target)));
    r.settle_time_h = c.duration_s / 3600.0;
    return r;
  }
  const Physics truth(p);
  const Physics model = model_physics(p);
  plant::Plant pl(p, s.from_rad, plant::equilibrium_input(truth, s.from_rad));
  if (s.from_rate_rad_s != 0.0) pl.set_initial_rate(s.from_rate_rad_s);
  fw::Controller ctl(model, p.safety, fw::ModeRequest::Maneuver);
  const double dt = p.controller.period_s;
  SettleTracker settle(c.settle_tol_rad);
  double min_cmd = std::numeric_limits<double>::infinity(), max_cmd = -min_cmd;
  std::vector<bool> applied(s.faults.size(), false);
  // One input reused (every field the loop sets is set each cycle, the others keep their
  // defaults): no zero fill of the whole struct per cycle.
  fw::SensedInput in;
  for (uint32_t k = 0;; ++k) {
    const double t = pl.state().t_s;
    for (size_t i = 0; i < s.faults.size(); ++i) {
      if (applied[i] || s.faults[i].t_s > t + 1e-9) continue;
      const FaultSpec& f = *s.faults[i].spec;
      if (f.sensor) pl.set_sensor_fault(f.sensor_kind, f.value, f.duration_s);
      else pl.set_actuator_fault(f.actuator_kind, f.value, f.duration_s);
      applied[i] = true;
    }
    settle.add(t, pl.state().x.theta_rad, target);
    if (trace != nullptr && (trace->t_s.empty() || t >= trace->t_s.back() + trace->every_s - 1e-9)) {
      trace->t_s.push_back(t);
      trace->theta_rad.push_back(pl.state().x.theta_rad);
    }
    in.has_sample = false;
    in.sample_counter = 0;
    in.sample_time_s = 0.0;
    in.x = TetherState{};
    in.invalid_frames = 0;
    if (const auto rd = pl.sense()) {
      if (angle_in_range(rd->theta_rad) && pl.sensor_fault().kind != plant::SensorFault::NotANumber) {
        in.has_sample = true;
        in.sample_counter = k & 0xFFFFu;
        in.sample_time_s = wire_value<FrameId::SensorTime, 1>(rd->t_s);
        in.x.theta_rad = wire_value<FrameId::SensorAngle, 1>(rd->theta_rad);
        in.x.rate_rad_s = wire_value<FrameId::SensorRate, 1>(rd->rate_rad_s);
      } else {
        in.invalid_frames = 1;
      }
    }
    const plant::ActuatorStatus& as = pl.actuator();
    in.has_actuator = true;
    // As the rig's plant tags its telemetry (PlantActuator, PlantElectrical): the sample index
    // mod 256, the low byte of the sensor frames' counter (plant/plant_node.cpp).
    in.actuator_sample_counter = static_cast<uint8_t>(k & 0xFFu);
    in.open_circuit = as.applied.open_circuit;
    in.res_applied_ohm =
        wire_value<FrameId::PlantActuator, 1>(as.applied.open_circuit ? 0.0 : as.applied.res_u_ohm);
    in.setpoint_lost = as.setpoint_lost;
    const fw::ControllerOutput out = ctl.step(in, dt);
    if (out.saturation != Saturation::None) r.saturated_s += dt;
    if (out.mode == fw::Mode::Safe) r.safe_s += dt;
    if (out.setpoint_valid) {
      ResistorInput u;  // field by field (out.command was just written field by field)
      u.open_circuit = out.command.open_circuit;
      u.res_u_ohm = u.open_circuit ? out.command.res_u_ohm
                                   : wire_value<FrameId::ResistorSetpoint, 1>(out.command.res_u_ohm);
      const double v = u.open_circuit ? p.actuator.res_u_max_ohm : u.res_u_ohm;
      // v is finite (the guard's range, then the wire's) and never -0: fmin/fmax's NaN and
      // signed-zero rules cannot apply, and the comparisons spare two libm calls per cycle.
      min_cmd = v < min_cmd ? v : min_cmd;
      max_cmd = v > max_cmd ? v : max_cmd;
      pl.command(u);
    }
    if (t >= c.duration_s - 1e-9) break;
    pl.step(dt);
  }
  const double th = pl.state().x.theta_rad;
  r.final_theta_deg = rad_to_deg(wrap_angle_rad(th));
  r.final_error_deg = std::abs(rad_to_deg(wrap_angle_rad(th - target)));
  r.settle_time_h = settle.settle_time_s() / 3600.0;
  r.min_res_u_ohm = std::isfinite(min_cmd) ? min_cmd : 0.0;
  r.max_res_u_ohm = std::isfinite(max_cmd) ? max_cmd : 0.0;
  r.ok = true;
  if (r.final_error_deg > rad_to_deg(c.settle_tol_rad)) {
    r.ok = false;
    r.reason = "final error above the settle tolerance";
  } else if (settle.settle_time_s() > c.max_settle_s) {
    r.ok = false;
    r.reason = "settled later than max_settle_h";
  }
  return r;
}

}  // namespace tether::mc
