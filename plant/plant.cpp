#include "plant/plant.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/equilibria.hpp"

namespace tether::plant {

const char* to_string(SensorFault f) {
  switch (f) {
    case SensorFault::None: return "none";
    case SensorFault::StuckAt: return "stuck_at";
    case SensorFault::StuckHold: return "stuck_hold";
    case SensorFault::BiasStep: return "bias_step";
    case SensorFault::NoiseBurst: return "noise_burst";
    case SensorFault::NotANumber: return "nan";
    case SensorFault::OutOfRange: return "out_of_range";
    case SensorFault::Dropout: return "dropout";
    case SensorFault::Drift: return "drift";
  }
  return "?";
}

const char* to_string(ActuatorFault f) {
  switch (f) {
    case ActuatorFault::None: return "none";
    case ActuatorFault::StuckAt: return "stuck_at";
    case ActuatorFault::StuckOpen: return "stuck_open";
  }
  return "?";
}

namespace {
double quantize_step(double v, double q) { return q > 0.0 ? std::round(v / q) * q : v; }
}  // namespace

// ---------------------------------------------------------------- sensor
SensorModel::SensorModel(const SensorParams& p)
    : p_(p), rng_(static_cast<uint64_t>(std::max(0.0, p.seed))) {}

void SensorModel::expire_faults(double t_s) {
  if (fault_.kind != SensorFault::None && fault_.timed && t_s >= fault_.until_s) fault_ = {};
}

std::optional<SensorReading> SensorModel::read(double t_s, const TetherState& x) {
  expire_faults(t_s);
  double n_theta = 0.0, n_rate = 0.0;
  if (p_.theta_noise_rad == 0.0 && p_.rate_noise_rad_s == 0.0 && fault_.kind != SensorFault::NoiseBurst) {
    skipped_draws_ += 2;  // unused here; drawn before the next reading that uses its draws
  } else {
    for (; skipped_draws_ > 0; --skipped_draws_) normal_(rng_);
    n_theta = normal_(rng_);
    n_rate = normal_(rng_);
  }
  SensorReading r;
  r.t_s = t_s;
  double theta = x.theta_rad + p_.theta_bias_rad + p_.theta_noise_rad * n_theta;
  double rate = x.rate_rad_s + p_.rate_bias_rad_s + p_.rate_noise_rad_s * n_rate;
  switch (fault_.kind) {
    case SensorFault::None:
    case SensorFault::StuckAt:
    case SensorFault::StuckHold:
    case SensorFault::NotANumber:
    case SensorFault::OutOfRange:
    case SensorFault::Dropout: break;
    case SensorFault::BiasStep: theta += fault_.value; break;
    case SensorFault::Drift: theta += fault_.value * std::max(0.0, t_s - fault_.since_s); break;
    case SensorFault::NoiseBurst:
      theta += fault_.value * n_theta;
      rate += fault_.value * 1e-3 * n_rate;
      break;
  }
  r.theta_rad = quantize_step(wrap_angle_rad(theta), p_.theta_quantization_rad);
  r.rate_rad_s = quantize_step(rate, p_.rate_quantization_rad_s);
  switch (fault_.kind) {
    case SensorFault::None: last_healthy_ = r; return r;
    case SensorFault::BiasStep:
    case SensorFault::Drift:
    case SensorFault::NoiseBurst: r.faulted = true; return r;
    case SensorFault::StuckAt:
      r.theta_rad = fault_.value;
      r.rate_rad_s = 0.0;
      r.faulted = true;
      return r;
    case SensorFault::StuckHold:
      r.theta_rad = last_healthy_.theta_rad;
      r.rate_rad_s = last_healthy_.rate_rad_s;
      r.faulted = true;
      return r;
    case SensorFault::NotANumber:
      r.theta_rad = std::numeric_limits<double>::quiet_NaN();
      r.faulted = true;
      return r;
    case SensorFault::OutOfRange:
      r.theta_rad = fault_.value;
      r.faulted = true;
      return r;
    case SensorFault::Dropout: return std::nullopt;
  }
  return r;
}

// ---------------------------------------------------------------- actuator
ActuatorModel::ActuatorModel(const ActuatorParams& p, const ResistorInput& initial) : p_(p) {
  s_.commanded = initial;
  s_.commanded.res_u_ohm = std::clamp(initial.res_u_ohm, 0.0, p_.res_u_max_ohm);
  slewed_ohm_ = quantize(s_.commanded.res_u_ohm);
  s_.applied = effective_target();
}

double ActuatorModel::quantize(double res_ohm) const {
  return std::clamp(quantize_step(res_ohm, p_.quantization_ohm), 0.0, p_.res_u_max_ohm);
}

bool ActuatorModel::command(const ResistorInput& sp, double t_s) {
  const bool valid = sp.open_circuit || (std::isfinite(sp.res_u_ohm) && sp.res_u_ohm >= 0.0);
  if (!valid) {
    ++s_.rejected;
    return false;
  }
  ++s_.accepted;
  // Field by field: sp was just written as two stores (a 16-byte copy would stall on them).
  s_.commanded.open_circuit = sp.open_circuit;
  s_.commanded.res_u_ohm = sp.res_u_ohm;
  s_.res_clamped = !sp.open_circuit && sp.res_u_ohm > p_.res_u_max_ohm;
  if (s_.res_clamped) {
    ++s_.clamped;
    s_.commanded.res_u_ohm = p_.res_u_max_ohm;
  }
  if (sp.open_circuit && !std::isfinite(sp.res_u_ohm)) s_.commanded.res_u_ohm = slewed_ohm_;
  s_.last_setpoint_s = t_s;
  s_.have_setpoint = true;
  s_.setpoint_lost = false;
  if (p_.slew_ohm_per_s <= 0.0 && !sp.open_circuit) slewed_ohm_ = quantize(s_.commanded.res_u_ohm);
  s_.applied = effective_target();
  return true;
}

void ActuatorModel::expire_faults(double t_s) {
  if (fault_.kind != ActuatorFault::None && fault_.timed && t_s >= fault_.until_s) fault_ = {};
}

ResistorInput ActuatorModel::effective_target() const {
  switch (fault_.kind) {
    case ActuatorFault::StuckAt: return ResistorInput{false, fault_.value_ohm};
    case ActuatorFault::StuckOpen: return ResistorInput{true, slewed_ohm_};
    case ActuatorFault::None: break;
  }
  return ResistorInput{s_.commanded.open_circuit, slewed_ohm_};
}

void ActuatorModel::check_timeout(double t_s) {
  const bool lost = (t_s - s_.last_setpoint_s) > p_.setpoint_timeout_s;
  if (lost && !s_.setpoint_lost) ++s_.loss_events;
  s_.setpoint_lost = lost;
}

ResistorInput ActuatorModel::advance(double t_s, double dt_s) {
  expire_faults(t_s);
  if (!s_.commanded.open_circuit) {
    const double target = quantize(s_.commanded.res_u_ohm);
    if (p_.slew_ohm_per_s > 0.0) {
      const double max_change = p_.slew_ohm_per_s * dt_s;
      slewed_ohm_ += std::clamp(target - slewed_ohm_, -max_change, max_change);
    } else {
      slewed_ohm_ = target;
    }
  }
  // The input is held over the interval at the value reached at its end (the slew is applied
  // per substep, so the error is one substep's change at most).
  s_.applied = effective_target();
  check_timeout(t_s + dt_s);
  return s_.applied;
}

// ---------------------------------------------------------------- plant
ResistorInput equilibrium_input(const Physics& ph, double theta_rad) {
  const ResistanceResult r = equilibrium_resistance(ph, theta_rad);
  if (!r.feasible || !std::isfinite(r.res_u_ohm) || r.res_u_ohm < 0.0 ||
      r.res_u_ohm > ph.params().actuator.res_u_max_ohm) {
    return ResistorInput{true, 0.0};
  }
  return ResistorInput{false, r.res_u_ohm};
}

Plant::Plant(const Params& p, double theta0_rad, const ResistorInput& initial)
    : params_(p), physics_(p), thermal_(p), actuator_(p.actuator, initial), sensor_(p.sensor) {
  st_.x = TetherState{theta0_rad, 0.0};
  st_.th = thermal_.initial();
}

void Plant::step(double dt_s) {
  if (!(dt_s > 0.0)) return;
  const double h = params_.plant.step_s;
  double remaining = dt_s;
  while (remaining > 1e-12 * dt_s) {
    const double sub = remaining > h * (1.0 + 1e-9) ? h : remaining;
    const ResistorInput u = actuator_.advance(st_.t_s, sub);
    if (thermal_.any_on()) {
      const TruthStep s = truth_step(physics_, thermal_, st_.t_s, TruthState{st_.x, st_.th}, u, sub);
      st_.bank_derated = s.bank.derated;
      st_.bank_applied = s.bank.applied;
      if (s.bank.derated) ++st_.derated_substeps;
      st_.x = s.s.x;
      st_.th = s.s.th;
    } else {
      st_.x = rk4_step(physics_, st_.t_s, st_.x, u, sub);
    }
    st_.t_s += sub;
    remaining -= sub;
    ++st_.substeps;
  }
  sensor_.expire_faults(st_.t_s);
  actuator_.expire_faults(st_.t_s);
}

void Plant::set_sensor_fault(SensorFault kind, double value, double duration_s) {
  SensorFaultState f;
  f.kind = kind;
  f.value = value;
  f.since_s = st_.t_s;
  f.timed = duration_s > 0.0;
  f.until_s = st_.t_s + duration_s;
  sensor_.set_fault(f);
}

void Plant::set_actuator_fault(ActuatorFault kind, double value_ohm, double duration_s) {
  ActuatorFaultState f;
  f.kind = kind;
  f.value_ohm = value_ohm;
  f.timed = duration_s > 0.0;
  f.until_s = st_.t_s + duration_s;
  actuator_.set_fault(f);
  // The fault acts from now on, not from the next substep.
  actuator_.advance(st_.t_s, 0.0);
}

}  // namespace tether::plant
