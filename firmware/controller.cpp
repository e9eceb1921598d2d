#include "firmware/controller.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <numbers>

#include "common/equilibria.hpp"

namespace tether::fw {

namespace {
// Eq. 13's actuator mapping (common/control.hpp) redone with another Res_i and the ED torque
// scale: the law's total resistance Res_u + Res_i = k_ed num / den (num, Eq. 13's ED terms, times
// k_ed; k_ed = 1 exactly leaves it bit for bit), the estimated Res_i subtracted instead of the
// model's.
ControlOutput with_res_i(ControlOutput law, double res_i_model_ohm, double res_i_ohm, double k_ed,
                         double max_ohm) {
  if (!std::isfinite(law.res_u_unclamped_ohm)) return law;  // open circuit either way
  map_total_resistance(k_ed * (law.res_u_unclamped_ohm + res_i_model_ohm), res_i_ohm, max_ohm, law);
  return law;
}
}  // namespace

const char* to_string(Mode m) {
  const char* name = can::to_string(static_cast<can::ControllerMode>(m));  // same values
  return name != nullptr ? name : "unknown";
}

const char* to_string(ModeRequest m) {
  switch (m) {
    case ModeRequest::None: return "none";
    case ModeRequest::Standby: return "standby";
    case ModeRequest::Hold: return "hold";
    case ModeRequest::Maneuver: return "maneuver";
    case ModeRequest::Safe: return "safe";
  }
  return "unknown";
}

bool parse_mode_request(const char* s, ModeRequest& out) {
  static constexpr struct {
    const char* name;
    ModeRequest m;
  } kNames[] = {{"standby", ModeRequest::Standby},
                {"hold", ModeRequest::Hold},
                {"maneuver", ModeRequest::Maneuver},
                {"safe", ModeRequest::Safe}};
  if (s == nullptr) return false;
  for (const auto& n : kNames) {
    if (std::strcmp(n.name, s) == 0) {
      out = n.m;
      return true;
    }
  }
  return false;
}

const char* to_string(Law l) { return l == Law::MinTime ? "mintime" : "eq13"; }

bool parse_law(const char* s, Law& out) {
  if (s == nullptr) return false;
  if (std::strcmp(s, "eq13") == 0) {
    out = Law::Eq13;
    return true;
  }
  if (std::strcmp(s, "mintime") == 0) {
    out = Law::MinTime;
    return true;
  }
  return false;
}

const char* fault_bit_name(int bit) {
  static constexpr const char* kNames[kFaultBitCount] = {
      "stale", "invalid", "time", "jump", "e2e", "heartbeat", "sequence", "guard", "actuator",
      "frozen", "foreign", "stall"};
  return (bit >= 0 && bit < kFaultBitCount) ? kNames[bit] : "unknown";
}

const char* to_string(RequestResult r) {
  switch (r) {
    case RequestResult::Accepted: return "accepted";
    case RequestResult::Empty: return "empty request";
    case RequestResult::BadMode: return "bad mode";
    case RequestResult::BadTarget: return "bad target";
    case RequestResult::BadGains: return "bad gains";
    case RequestResult::LawInManeuver: return "law change during a maneuver (send it with a new target, or in hold)";
  }
  return "unknown";
}

TargetCheck check_target(const Physics& ph, double target_rad) {
  TargetCheck r;
  if (!std::isfinite(target_rad) || target_rad <= -std::numbers::pi ||
      target_rad > std::numbers::pi) {
    r.reason = "target outside (-180, 180] deg";
    return r;
  }
  const ResistanceResult eq = equilibrium_resistance(ph, target_rad);
  const double max_ohm = ph.params().actuator.res_u_max_ohm;
  if (!eq.feasible || !(eq.res_u_ohm >= 0.0) || !(eq.res_u_ohm <= max_ohm)) {
    r.reason = "target is not an equilibrium for any resistance in the actuator range";
    return r;
  }
  // Stability of the equilibrium at rest: the rate term of Eq. 10 always damps, so the sign of
  // the stiffness d(theta2ddot)/d(theta2) decides.
  const ResistorInput u{false, eq.res_u_ohm};
  const double h = 1e-6;
  const double fp = ph.derivatives(0.0, TetherState{target_rad + h, 0.0}, u).rate_rad_s;
  const double fm = ph.derivatives(0.0, TetherState{target_rad - h, 0.0}, u).rate_rad_s;
  if (!((fp - fm) / (2.0 * h) < 0.0)) {
    r.reason = "target is an unstable equilibrium";
    return r;
  }
  r.ok = true;
  r.res_u_ohm = eq.res_u_ohm;
  return r;
}

bool check_gains(double wn_rad_s, double zeta) {
  const ParamSpec* wn = find_param("controller.wn_rad_s");
  const ParamSpec* z = find_param("controller.zeta");
  if (wn == nullptr || z == nullptr) return false;
  return std::isfinite(wn_rad_s) && std::isfinite(zeta) && wn_rad_s >= wn->min &&
         wn_rad_s <= wn->max && zeta >= z->min && zeta <= z->max;
}

ReferencePoint resume_reference(const ResumePlan& plan, double target_rad, double tau_s) {
  const double w = plan.wn_rad_s;
  const double e0 = plan.e0_rad;
  const double c = plan.v0_rad_s + w * e0;
  const double ex = std::exp(-w * tau_s);
  ReferencePoint p;
  p.r_rad = target_rad + (e0 + c * tau_s) * ex;
  p.r_dot_rad_s = (plan.v0_rad_s - w * c * tau_s) * ex;
  p.r_ddot_rad_s2 = (-w * plan.v0_rad_s - w * c + w * w * c * tau_s) * ex;
  return p;
}

ResumePlan plan_resume(const TetherState& x, double target_rad, double wn_min_rad_s,
                       double wn_max_rad_s, double lo_rad, double hi_rad) {
  ResumePlan best;
  const auto inside = [lo_rad, hi_rad](double th) { return th >= lo_rad && th <= hi_rad; };
  if (!std::isfinite(x.theta_rad) || !std::isfinite(x.rate_rad_s) || !std::isfinite(target_rad) ||
      !(wn_min_rad_s > 0.0) || !(wn_max_rad_s >= wn_min_rad_s) || !inside(x.theta_rad) ||
      !inside(target_rad)) {
    return best;
  }
  const double e0 = x.theta_rad - target_rad;
  const double v0 = x.rate_rad_s;
  for (double w = wn_min_rad_s; w <= wn_max_rad_s * (1.0 + 1e-12); w *= 1.05) {
    const double c = v0 + w * e0;
    double extremum = x.theta_rad;
    if (c != 0.0) {
      const double tau = v0 / (w * c);
      if (tau > 0.0) extremum = target_rad + (e0 + c * tau) * std::exp(-w * tau);
    }
    if (inside(extremum)) {
      best.ok = true;
      best.wn_rad_s = w;
      best.e0_rad = e0;
      best.v0_rad_s = v0;
      best.extremum_rad = extremum;
      return best;
    }
  }
  return best;
}

Controller::Controller(const Physics& ph, const SafetyParams& safety)
    : Controller(ph, safety, ModeRequest::None) {}

Controller::Controller(const Physics& ph, const SafetyParams& safety, ModeRequest initial_mode)
    : Controller(ph, safety, initial_mode, false) {}

Controller::Controller(const Physics& ph, const SafetyParams& safety, ModeRequest initial_mode,
                       bool start_in_auto_safe)
    : est_enabled_(ph.params().estimator.enabled != 0),
      fdi_(ph.params().estimator),
      ph_(ph),
      lim_(safety),
      resume_lo_rad_(deg_to_rad(safety.resume_theta_min_deg)),
      resume_hi_rad_(deg_to_rad(safety.resume_theta_max_deg)) {
  const Params& p = ph_.params();
  period_s_ = p.controller.period_s;
  jump_window_s_ = lim_.time_jump_cycles * period_s_;
  jump_window_eps_s_ = 1e-9 * period_s_;
  jump_window_with_eps_s_ = jump_window_s_ + jump_window_eps_s_;
  jump_check_max_s_ = lim_.jump_check_max_cycles * period_s_;
  stale_after_s_ = (lim_.stale_cycles - 1e-9) * period_s_;
  actuator_slack_ohm_ = p.actuator.slew_ohm_per_s * period_s_ + 0.5 * p.actuator.quantization_ohm;
  blind_after_s_ = (static_cast<double>(p.controller.track_blind_cycles) - 1e-9) * period_s_;
  res_max_ohm_ = p.actuator.res_u_max_ohm;
  target_rad_ = deg_to_rad(p.controller.target_deg);
  const TargetCheck tc = check_target(ph_, target_rad_);
  target_res_u_ohm_ = tc.ok ? tc.res_u_ohm : res_max_ohm_;
  wn_rad_s_ = p.controller.wn_rad_s;
  zeta_ = p.controller.zeta;
  gains_ = ControlGains::from(zeta_, wn_rad_s_);
  law_ = p.controller.law == 1 ? Law::MinTime : Law::Eq13;
  mt_cfg_ = mintime_config(p, p.controller.period_s);
  mt_cfg_.sliced = true;  // a plan is computed a slice per cycle
  update_law_amplifications();
  if (initial_mode == ModeRequest::Safe) {
    enter(Mode::Safe);
    manual_safe_ = true;
  } else if (start_in_auto_safe) {
    // A restart during auto SAFE: SAFE again, returning to the operator's mode only after
    // recover_cycles healthy samples and (for MANEUVER) through the gate.
    resume_mode_ = initial_mode == ModeRequest::Hold       ? Mode::Hold
                   : initial_mode == ModeRequest::Maneuver ? Mode::Maneuver
                                                           : Mode::Standby;
    enter(Mode::Safe);
    ++c_.safe_entries;
  } else {
    pending_ = initial_mode;
  }
}

void Controller::enter(Mode m) {
  // Only enter_maneuver_through_gate() may enter MANEUVER from another mode.
  if (m == Mode::Maneuver && mode_ != Mode::Maneuver) {
    plan_pending_ = true;
    mt_plan_pending_ = true;
  }
  if (m != Mode::Maneuver) {
    plan_pending_ = false;
    have_plan_ = false;
  }
  mode_ = m;
}

bool Controller::enter_maneuver_through_gate() {
  if (mode_ == Mode::Maneuver) return true;
  if (!resume_allowed()) return false;
  enter(Mode::Maneuver);
  ++c_.maneuver_entries;
  return true;
}

bool Controller::resume_allowed() const {
  if (!have_good_) return false;
  if (!(std::fabs(good_x_.rate_rad_s) <= lim_.resume_rate_max_rad_s)) return false;
  // A target outside the resume set (an operator's choice near 0 or -180 deg): the set cannot
  // be used, the resume is plain Eq. 13 as before.
  if (!(target_rad_ >= resume_lo_rad_ && target_rad_ <= resume_hi_rad_)) {
    return true;
  }
  return plan_resume(good_x_, target_rad_, wn_rad_s_, lim_.resume_wn_max_factor * wn_rad_s_,
                     resume_lo_for(good_x_), resume_hi_for(good_x_))
      .ok;
}

double Controller::resume_lo_for(const TetherState& x) const {
  return std::isfinite(x.theta_rad) ? std::min(resume_lo_rad_, x.theta_rad) : resume_lo_rad_;
}
double Controller::resume_hi_for(const TetherState& x) const {
  return std::isfinite(x.theta_rad) ? std::max(resume_hi_rad_, x.theta_rad) : resume_hi_rad_;
}

ModeRequest Controller::operator_mode() const {
  auto as_request = [](Mode m) {
    switch (m) {
      case Mode::Hold: return ModeRequest::Hold;
      case Mode::Maneuver: return ModeRequest::Maneuver;
      case Mode::Safe: return ModeRequest::Safe;
      default: return ModeRequest::Standby;
    }
  };
  if (manual_safe_) return ModeRequest::Safe;
  if (mode_ == Mode::Boot) return pending_ == ModeRequest::None ? ModeRequest::Standby : pending_;
  if (mode_ == Mode::Safe) return as_request(resume_mode_);
  if ((mode_ == Mode::Standby || mode_ == Mode::Hold) && pending_ != ModeRequest::None) {
    return pending_;
  }
  return as_request(mode_);
}

ResistorInput Controller::hold_command() const { return ResistorInput{false, target_res_u_ohm_}; }

uint16_t Controller::check_sample(const SensedInput& in) {
  const TetherState& x = in.x;
  // The sample's time, whatever its reading: the plant clock unless it is not a time or jumps
  // ahead of the controller's own elapsed time (a restart going back is plausible).
  sample_time_plausible_ =
      std::isfinite(in.sample_time_s) && in.sample_time_s >= 0.0 &&
      (!have_ref_ || in.sample_time_s - ref_time_s_ <=
                         t_s_ - ref_ctrl_time_s_ + jump_window_s_ + jump_window_eps_s_);
  if (!std::isfinite(x.theta_rad) || !std::isfinite(x.rate_rad_s) ||
      !std::isfinite(in.sample_time_s) || in.sample_time_s < 0.0 ||
      std::fabs(x.theta_rad) > std::numbers::pi + 1e-12 ||
      std::fabs(x.rate_rad_s) > lim_.rate_limit_rad_s) {
    return kFaultInvalid;
  }
  uint16_t f = 0;
  if (have_ref_) {
    const double dts = in.sample_time_s - ref_time_s_;
    const double dtc = t_s_ - ref_ctrl_time_s_;
    if (!(dts > 0.0)) {
      f |= kFaultTime;
    } else if (dts > dtc + jump_window_with_eps_s_) {
      // Ahead: not a reference until confirmed (see the header).
      ++c_.time_jumps_ahead;
      const double da = in.sample_time_s - ahead_time_s_;
      const bool agrees = ahead_n_ > 0 && da > 0.0 && da <= t_s_ - ahead_ctrl_time_s_ + jump_window_with_eps_s_;
      ahead_n_ = agrees ? ahead_n_ + 1 : 1;
      ahead_time_s_ = in.sample_time_s;
      ahead_ctrl_time_s_ = t_s_;
      if (ahead_n_ < lim_.time_jump_confirm_samples) return kFaultTime;
      ++c_.time_rereferences;
      sample_time_plausible_ = true;
      f |= kFaultTime;
    } else if (dts <= jump_check_max_s_) {
      const double predicted = ref_x_.theta_rad + 0.5 * (ref_x_.rate_rad_s + x.rate_rad_s) * dts;
      if (std::fabs(wrap_angle_rad(x.theta_rad - predicted)) > lim_.jump_tol_rad) f |= kFaultJump;
      const double moved = std::fabs(wrap_angle_rad(x.theta_rad - ref_x_.theta_rad));
      const double should_move = std::fabs(0.5 * (ref_x_.rate_rad_s + x.rate_rad_s) * dts);
      if (moved < lim_.frozen_theta_eps_rad && should_move >= lim_.frozen_min_motion_rad) {
        f |= kFaultFrozen;
      }
    }
  }
  ahead_n_ = 0;
  have_ref_ = true;
  ref_time_s_ = in.sample_time_s;
  ref_ctrl_time_s_ = t_s_;
  ref_x_ = x;
  return f;
}

bool Controller::actuator_disagrees(const SensedInput& in) const {
  if (in.setpoint_lost) return true;
  bool any_open = false;
  for (size_t i = 0; i < recent_count_; ++i) {
    const ResistorInput& c = recent_cmd_[i];
    if (c.open_circuit) {
      any_open = true;
      continue;
    }
    if (in.open_circuit) continue;
    const double tol = std::max(lim_.actuator_tol_ohm, lim_.actuator_tol_frac * c.res_u_ohm) + actuator_slack_ohm_;
    if (std::fabs(in.res_applied_ohm - c.res_u_ohm) <= tol) return false;  // NaN disagrees
  }
  return !(in.open_circuit && any_open);
}

ResistorInput Controller::safe_damping_command(const ResistorInput& hold) const {
  // theta2ddot is affine in the conductance G = 1/(Res_u + Res_i): theta2ddot = a0 + b G.
  const double t = good_sample_time_s_;
  const double res_i = ph_.derived().res_i_ohm;
  const double g_hold = 1.0 / (hold.res_u_ohm + res_i);
  const double a0 = ph_.derivatives_conductance(t, good_x_, 0.0).rate_rad_s;
  const double b = (ph_.derivatives_conductance(t, good_x_, g_hold).rate_rad_s - a0) / g_hold;
  const double wanted = a0 + b * g_hold - lim_.safe_damping_per_s * good_x_.rate_rad_s;
  if (!(std::fabs(b) > 0.0) || !std::isfinite(wanted)) return hold;
  const double g_max = 1.0 / res_i;                 // Res_u = 0
  const double g_min = 1.0 / (res_max_ohm_ + res_i);  // Res_u = max; below it: open
  const double g = std::clamp((wanted - a0) / b, 0.0, g_max);
  if (g < 0.5 * g_min) return ResistorInput{true, res_max_ohm_};
  const double r = std::clamp(1.0 / g - res_i, 0.0, res_max_ohm_);
  return std::isfinite(r) ? ResistorInput{false, r} : hold;
}

namespace {
// The last point of the plant's step grid at or before t (see command_switch), and the next
// one after it. The 1e-9 relative slack keeps a sample instant computed as k * Ts on its grid point.
void plant_grid(double t, double ts, double h, double& at_or_before, double& next) {
  const double k = std::floor(t / ts + 1e-9);
  const double s = k * ts;
  const double j = std::floor((t - s) / h + 1e-9);
  at_or_before = std::min(s + j * h, t);
  next = std::min(s + (j + 1.0) * h, s + ts);
  if (next <= t) next = s + ts;  // t on the period's last partial step
}
}  // namespace

CommandSwitch command_switch(double t0_s, double t1_s, double sent_s, double margin_s, double sensor_period_s,
                             double step_s) {
  CommandSwitch r;
  if (!(std::isfinite(t0_s) && std::isfinite(t1_s) && t1_s > t0_s) || !std::isfinite(sent_s) ||
      !(sent_s <= t1_s) || !(std::isfinite(margin_s) && margin_s >= 0.0) ||
      !(std::isfinite(sensor_period_s) && sensor_period_s > 0.0) || !(std::isfinite(step_s) && step_s > 0.0)) {
    return r;
  }
  double g0 = 0.0, g1 = 0.0;
  plant_grid(sent_s, sensor_period_s, step_s, g0, g1);
  const double span = t1_s - t0_s;
  const auto from_t0 = [&](double g) { return std::clamp(g - t0_s, 0.0, span); };
  r.known = true;
  if (!(g1 <= sent_s + margin_s) || g1 >= t1_s) {
    r.at_s = from_t0(g0);
    return r;
  }
  const double p = (g1 - sent_s) / margin_s;  // margin_s > 0 here: g1 > sent_s
  const double a0 = from_t0(g0), a1 = from_t0(g1);
  r.at_s = std::clamp(p * a0 + (1.0 - p) * a1, 0.0, span);
  r.var_s2 = p * (1.0 - p) * (a1 - a0) * (a1 - a0);
  return r;
}

ControllerOutput Controller::step(const SensedInput& in, double dt_s) {
  if (!(dt_s >= 0.0) || !std::isfinite(dt_s)) dt_s = 0.0;
  const Mode mode_at_start = mode_;
  t_s_ += dt_s;
  ++c_.cycles;
  have_plant_time_ = in.has_plant_time && std::isfinite(in.plant_time_s);
  plant_time_s_ = in.plant_time_s;
  if (in.has_actuator) {
    mt_have_report_ = true;
    mt_report_s_ = t_s_;
  }
  CycleHealth h = evaluate_faults(in);
  if (est_enabled_) estimator_cycle(in, dt_s, h);  // step() alone guards both estimator calls
  transition(h);
  ControllerOutput out = command_for_mode(h, dt_s);
  guard(out, h);
  record(out, h, mode_at_start, dt_s);
  if (estimator_active()) estimator_record(out, h, dt_s);
  return out;
}

// ----- fault evaluation ----------------------------------------------------------------------

[[gnu::always_inline]] inline Controller::CycleHealth Controller::evaluate_faults(const SensedInput& in) {
  CycleHealth h;
  h.faults = frame_faults(in);
  h.faults |= actuator_faults(in);
  h.faults |= sample_faults(in, h.used);
  h.checks_passed = h.used;
  if (est_enabled_) return h;  // the healthy streak follows the FDI (estimator_cycle)
  if ((h.faults & kSafeFaults) != 0) {
    healthy_streak_ = 0;
  } else if (h.used) {
    ++healthy_streak_;
  }
  return h;
}

uint16_t Controller::frame_faults(const SensedInput& in) {
  uint16_t f = 0;
  if (in.foreign_frames > 0) {
    f |= kFaultForeign;
    c_.foreign_frames += in.foreign_frames;
  }
  if (in.stalled) {
    f |= kFaultStall;
    ++c_.stalls;
  }
  if (in.e2e_rejected > 0) {
    f |= kFaultE2e;
    c_.e2e_rejected_frames += in.e2e_rejected;
  }
  if (in.e2e_sequence > 0) {
    f |= kFaultSequence;
    c_.e2e_sequence_frames += in.e2e_sequence;
  }
  if (in.invalid_frames > 0) f |= kFaultInvalid;
  if (!in.plant_alive || in.plant_restarted) f |= kFaultHeartbeat;
  return f;
}

uint16_t Controller::actuator_faults(const SensedInput& in) {
  if (in.has_actuator && recent_count_ > 0) {
    ++c_.actuator_reports;
    if (actuator_disagrees(in)) {
      ++c_.actuator_mismatches;
      ++actuator_bad_streak_;
    } else {
      actuator_bad_streak_ = 0;
    }
  }
  const bool bad = actuator_bad_streak_ >= lim_.actuator_mismatch_cycles &&
                   lim_.actuator_mismatch_cycles > 0;
  return bad ? kFaultActuator : 0;
}

uint16_t Controller::sample_faults(const SensedInput& in, bool& used) {
  uint16_t f = 0;
  used = false;
  sample_time_plausible_ = false;
  if (in.has_sample) {
    const uint16_t sf = check_sample(in);
    if (sf == 0) {
      used = true;
      have_good_ = true;
      good_ctrl_time_s_ = t_s_;
      good_sample_time_s_ = in.sample_time_s;
      good_x_ = in.x;
      ++c_.samples_used;
    } else {
      f |= sf;
      ++c_.samples_rejected;
    }
  }
  if (have_good_ && t_s_ - good_ctrl_time_s_ >= stale_after_s_) {
    f |= kFaultStale;
  }
  return f;
}

// ----- mode transition -----------------------------------------------------------------------

void Controller::transition(const CycleHealth& h) {
  const bool serious = safe_fault(h);
  switch (mode_) {
    case Mode::Boot:
      if (h.used && !serious) enter(Mode::Standby);
      break;
    case Mode::Standby:
    case Mode::Hold:
    case Mode::Maneuver:
      if (serious) {
        // A MANEUVER the gate deferred is still what the operator asked for.
        resume_mode_ = pending_ == ModeRequest::Maneuver ? Mode::Maneuver : mode_;
        if (pending_ == ModeRequest::Maneuver) pending_ = ModeRequest::None;
        enter(Mode::Safe);
        ++c_.safe_entries;
      } else if (pending_ == ModeRequest::Maneuver &&
                 (mode_ == Mode::Standby || mode_ == Mode::Hold)) {
        if (enter_maneuver_through_gate()) {
          pending_ = ModeRequest::None;
        } else {
          ++c_.resume_deferred_cycles;  // retried next cycle
        }
      } else if (mode_ == Mode::Standby && pending_ == ModeRequest::Hold) {
        pending_ = ModeRequest::None;
        enter(Mode::Hold);
      } else if (mode_ == Mode::Standby && pending_ != ModeRequest::None) {
        pending_ = ModeRequest::None;
      }
      break;
    case Mode::Safe:
      if (!manual_safe_ && !serious && healthy_streak_ >= lim_.recover_cycles) recover_from_safe();
      break;
  }
}

void Controller::recover_from_safe() {
  if (resume_mode_ == Mode::Maneuver) {
    if (enter_maneuver_through_gate()) {
      ++c_.recoveries;
    } else {
      ++c_.resume_deferred_cycles;
    }
  } else {
    enter(resume_mode_);
    ++c_.recoveries;
  }
}

// ----- command for the mode ------------------------------------------------------------------

ControllerOutput Controller::command_for_mode(const CycleHealth& h, double dt_s) {
  ControllerOutput out;
  out.res_u_unclamped_ohm = 0.0;
  switch (mode_) {
    case Mode::Boot:
      break;
    case Mode::Standby:
      out.setpoint_valid = recent_count_ > 0;
      out.command = recent_cmd_[0];  // the last command sent (default-constructed if none)
      out.res_u_unclamped_ohm = recent_cmd_[0].res_u_ohm;
      break;
    case Mode::Hold:
      out.setpoint_valid = true;
      out.command = hold_command();
      out.res_u_unclamped_ohm = out.command.res_u_ohm;
      break;
    case Mode::Safe:
      safe_command(h, out);
      break;
    case Mode::Maneuver:
      maneuver_command(dt_s, out);
      break;
  }
  return out;
}

void Controller::safe_command(const CycleHealth& h, ControllerOutput& out) {
  out.setpoint_valid = true;
  out.command = hold_command();
  out.res_u_unclamped_ohm = out.command.res_u_ohm;
  const bool have_state = estimator_active() ? !est_->diverged()
                                             : h.used && (h.faults & kSensorFaults) == 0;
  if (mintime_blind()) {
    out.command = recent_cmd_[0];
    out.res_u_unclamped_ohm = out.command.res_u_ohm;
    mt_was_blind_ = true;
    return;
  }
  if (have_state && lim_.safe_damping_per_s > 0.0 && good_x_.rate_rad_s != 0.0) {
    out.command = safe_damping_command(out.command);
    out.res_u_unclamped_ohm = out.command.res_u_ohm;
    ++c_.safe_damping_cycles;
  }
}

void Controller::plan_if_pending() {
  if (!plan_pending_) return;
  plan_pending_ = false;
  plan_ = plan_resume(good_x_, target_rad_, wn_rad_s_, lim_.resume_wn_max_factor * wn_rad_s_,
                      resume_lo_for(good_x_), resume_hi_for(good_x_));
  have_plan_ = plan_.ok;
  plan_t0_s_ = good_ctrl_time_s_;
  if (have_plan_) ++c_.resume_plans;
}

bool Controller::mintime_blind() const {
  return law_ == Law::MinTime && mt_have_report_ && recent_count_ > 0 &&
         t_s_ - mt_report_s_ >= blind_after_s_;
}

void Controller::mintime_command(double dt_s, ControllerOutput& out) {
  if (mintime_blind()) {
    mt_was_blind_ = true;
    out.setpoint_valid = true;
    out.command = recent_cmd_[0];
    out.res_u_unclamped_ohm = out.command.res_u_ohm;
    out.tracking_reference = tracker_.has_plan();
    out.reference_rad = tracker_.ref().theta_rad;
    return;
  }
  if (mt_was_blind_) {  // reports are back: plan afresh from the estimated state
    mt_was_blind_ = false;
    tracker_.reset();
    mt_plan_pending_ = true;
  }
  const double t = good_sample_time_s_;
  const uint64_t plans = tracker_.plans(), replans = tracker_.replans();
  const uint64_t failures = tracker_.failures();
  if (mt_plan_pending_ || (!tracker_.active() && t >= mt_retry_after_s_)) {
    mt_plan_pending_ = false;
    tracker_.start(ph_, t, good_x_, target_rad_, mt_cfg_);
  }
  ControlOutput law{};
  // Where the command will apply, after the sample the law acts on (0: at its instant).
  const double latency_s = have_plant_time_ ? std::max(0.0, plant_time_s_ - t) : 0.0;
  if (tracker_.active()) law = tracker_.step(ph_, t, good_x_, latency_s);
  c_.mintime_plans += tracker_.plans() - plans;
  c_.mintime_replans += tracker_.replans() - replans;
  c_.mintime_plan_failures += tracker_.failures() - failures;
  if (!tracker_.has_plan() && !tracker_.planning() && !tracker_.detumbling()) {
    if (tracker_.failures() != failures) mt_retry_after_s_ = t + kReplanRetryS;
    return;  // no plan: Eq. 13 this cycle
  }
  out.setpoint_valid = true;
  out.command = law.command;
  out.res_u_unclamped_ohm = law.res_u_unclamped_ohm;
  out.saturation = law.saturation;
  out.tracking_reference = true;
  out.reference_rad = tracker_.ref().theta_rad;
  if (law.saturation != Saturation::None) {
    ++c_.saturated_cycles;
    c_.saturated_s += dt_s;
  }
}

void Controller::maneuver_command(double dt_s, ControllerOutput& out) {
  if (law_ == Law::MinTime) {
    mintime_command(dt_s, out);
    if (out.setpoint_valid) return;
  }
  plan_if_pending();
  out.reference_rad = target_rad_;
  // The law's output is built in place and read field by field (a whole-struct copy of
  // ResistorInput reads 16 bytes written as two stores: a store-forwarding stall every cycle).
  const auto eq13 = [&]() -> ControlOutput {
    if (have_plan_) {
      // Eq. 13 asks for theta2ddot = -term3 (at e = 0 and K1 = 0, term3 = K2 e); with
      // K1 = 0, K2 = 1 and target theta2 + a the law commands theta2ddot = a.
      const ReferencePoint r = resume_reference(plan_, target_rad_, t_s_ - plan_t0_s_);
      const double a = r.r_ddot_rad_s2 - gains_.k1_per_s * (good_x_.rate_rad_s - r.r_dot_rad_s) -
                       gains_.k2_per_s2 * (good_x_.theta_rad - r.r_rad);
      out.tracking_reference = true;
      out.reference_rad = r.r_rad;
      return control_law(ph_, good_sample_time_s_, good_x_, good_x_.theta_rad + a,
                         ControlGains{0.0, 1.0});
    }
    return control_law(ph_, good_sample_time_s_, good_x_, target_rad_, gains_);
  };
  const ControlOutput eq13_out = eq13();
  ControlOutput res_i_out{};
  const bool est_law = estimator_active() && (ph_.params().estimator.law_res_i != 0 ||
                                              est_->torque_scale_estimated());
  if (est_law) {
    const double res_i = ph_.params().estimator.law_res_i != 0 ? est_->res_i_ohm()
                                                                : ph_.derived().res_i_ohm;
    res_i_out = with_res_i(eq13_out, ph_.derived().res_i_ohm, res_i, est_->torque_scale(),
                           res_max_ohm_);
  }
  const ControlOutput& law = est_law ? res_i_out : eq13_out;
  out.setpoint_valid = true;
  out.command.open_circuit = law.command.open_circuit;
  out.command.res_u_ohm = law.command.res_u_ohm;
  out.saturation = law.saturation;
  if (law.saturation != Saturation::None) {
    ++c_.saturated_cycles;
    c_.saturated_s += dt_s;
  }
  // After the branch: not merged with res_u_ohm into one 16-byte copy (two stores in the law).
  out.res_u_unclamped_ohm = law.res_u_unclamped_ohm;
}

// ----- guard and record ----------------------------------------------------------------------

void Controller::guard(ControllerOutput& out, CycleHealth& h) {
  if (!out.setpoint_valid || setpoint_in_range(out.command, res_max_ohm_)) return;
  ++c_.guard_trips;
  h.faults |= kFaultGuard;
  out.command = hold_command();
  if (!setpoint_in_range(out.command, res_max_ohm_)) out.command = ResistorInput{true, 0.0};
}

void Controller::record(ControllerOutput& out, const CycleHealth& h, Mode mode_at_start,
                        double dt_s) {
  if (out.setpoint_valid) {
    for (size_t i = kRecentCommands - 1; i > 0; --i) {
      recent_cmd_[i] = recent_cmd_[i - 1];
      recent_sent_s_[i] = recent_sent_s_[i - 1];
    }
    recent_cmd_[0].open_circuit = out.command.open_circuit;  // field by field: see maneuver_command
    recent_cmd_[0].res_u_ohm = out.command.res_u_ohm;
    recent_sent_s_[0] = have_plant_time_ ? plant_time_s_ : std::numeric_limits<double>::quiet_NaN();
    if (recent_count_ < kRecentCommands) ++recent_count_;
  }
  if (mode_at_start == Mode::Safe) c_.safe_s += dt_s;
  // Only the bits set (none in a healthy cycle), lowest first.
  static_assert(kFaultBitCount > 0 && kFaultBitCount <= 16);
  for (unsigned m = h.faults & ((1u << kFaultBitCount) - 1u); m != 0; m &= m - 1u) {
    const int b = std::countr_zero(m);
    ++c_.fault_cycles[static_cast<size_t>(b)];
    if ((prev_faults_ & (1u << b)) == 0) ++c_.fault_events[static_cast<size_t>(b)];
  }
  prev_faults_ = h.faults;
  out.mode = mode_;
  out.law = law_;
  out.fault_flags = h.faults;
  out.target_rad = target_rad_;
  out.time_s = t_s_;
  out.sample_used = h.used;
  out.sample_time_plausible = sample_time_plausible_;
  out.healthy_streak = healthy_streak_;
}

// ----- estimator and FDI ---------------------------------------------------------------------

bool Controller::safe_fault(const CycleHealth& h) const {
  if (!estimator_active()) return (h.faults & kSafeFaults) != 0;
  constexpr uint16_t kWithEstimator = kSafeFaults & ~kSensorFaults & ~kFaultHeartbeat;
  return (h.faults & kWithEstimator) != 0 || h.plant_restarted || h.fdi == FdiDecision::Safe;
}

void Controller::estimator_cycle(const SensedInput& in, double dt_s, CycleHealth& h) {
  h.plant_restarted = in.plant_restarted;
  if (in.plant_restarted && est_) {
    est_.reset();  // the truth itself jumped: start again from the next good sample
    est_snap_.reset();
    fdi_ = FaultMonitor(ph_.params().estimator);
    reports_ = {};  // the plant's counters start again too
    have_est_input_end_ = false;
    ++c_.estimator_restarts;
  }
  const bool reading = in.has_sample && sample_time_plausible_ &&
                       (h.faults & (kFaultInvalid | kFaultTime)) == 0 &&
                       std::isfinite(in.x.theta_rad) && std::isfinite(in.x.rate_rad_s);
  Measurement z;
  if (reading) z = Measurement{in.x.theta_rad, in.x.rate_rad_s};
  const bool report = in.has_actuator && std::isfinite(in.res_applied_ohm) && in.res_applied_ohm >= 0.0;
  const ResistorInput report_applied{in.open_circuit, in.open_circuit ? res_max_ohm_ : in.res_applied_ohm};
  if (report) {
    reports_[reports_next_] = ActuatorReport{true, in.actuator_sample_counter, t_s_, report_applied};
    reports_next_ = (reports_next_ + 1) % kActuatorReports;
  }
  const auto sample_mod = static_cast<uint8_t>(in.sample_counter & 0xFFu);
  consistent_checks_ = h.checks_passed ? consistent_checks_ + 1 : 0;
  const EstimatorParams& tune = ph_.params().estimator;
  bool used = false;
  FdiDecision decision = last_fdi_.decision;
  if (!est_) {
    if (h.checks_passed && reading) {
      est_.emplace(ph_, tune, in.sample_time_s, Estimator::initial_state(ph_, z));
      est_snap_ = est_->snapshot();
      est_sample_time_s_ = in.sample_time_s;
      est_coasted_s_ = 0.0;
      est_at_sample_ = true;
      est_sample_counter_ = sample_mod;
      have_est_input_end_ = false;
      snap_have_input_end_ = false;
      coast_points_n_ = 0;
      last_fdi_ = FdiOutput{};
      decision = FdiDecision::Estimate;
      used = true;
    }
  } else if (reading || dt_s > 0.0) {  // an idle cycle (no time, no sample) changes nothing
    double dt_pred = dt_s;
    if (reading) {
      const double elapsed_s = in.sample_time_s - est_sample_time_s_;
      if (est_coasted_s_ > 0.0 && elapsed_s >= 0.0 && elapsed_s < est_coasted_s_ - 1e-9 * period_s_ &&
          est_snap_) {
        rewind_coast(elapsed_s);  // the coast ran ahead of the plant (see the header's "Rewind")
        ++c_.estimator_rewinds;
      }
      dt_pred = std::max(0.0, elapsed_s - est_coasted_s_);
      est_sample_time_s_ = in.sample_time_s;
      est_coasted_s_ = 0.0;
    } else {
      est_coasted_s_ += dt_s;
    }
    if (report) {
      reported_ = report_applied;
      have_reported_ = true;
    }
    // The last command, unless the actuator reports disagree with the commands (then the
    // last report): deterministic while they agree, whichever cycle a report arrives in.
    const bool disagree = have_reported_ && (actuator_bad_streak_ > 0 || (h.faults & kFaultActuator) != 0);
    ResistorInput applied = recent_count_ > 0 ? recent_cmd_[0] : ResistorInput{};
    bool known = recent_count_ > 0;
    if (disagree || (!known && have_reported_)) {
      applied = reported_;
      known = true;
    }
    if (dt_pred > Estimator::kMaxPredictS) {  // see the header: one cycle predicts at most this
      ++c_.estimator_long_gaps;
      dt_pred = Estimator::kMaxPredictS;
    }
    const bool timed = in.command_timing_unknown && reading && known;
    if (timed) {  // see the header's "predict": real time, the reports at both ends
      ResistorInput after = recent_count_ > 0 ? recent_cmd_[0] : applied;
      if (const ActuatorReport* r = report_for(sample_mod)) after = r->applied;
      ResistorInput before = have_est_input_end_ ? est_input_end_ : have_reported_ ? reported_ : after;
      if (const ActuatorReport* r = est_at_sample_ ? report_for(est_sample_counter_) : nullptr) {
        before = r->applied;
      }
      if (dt_pred > 0.0) {
        // The switch is to the newest command the report at this sample shows (within the
        // report's LSB), or rather to the oldest of the run of consecutive commands that all
        // show as it (the resistance became the reported one when the first of them arrived;
        // the law's first commands from rest differ by less than the LSB); none of them: the
        // mid-interval model.
        const auto shows = [&after](const ResistorInput& c) {
          return c.open_circuit == after.open_circuit &&
                 (c.open_circuit || std::fabs(c.res_u_ohm - after.res_u_ohm) <= kReportMatchOhm);
        };
        double sent_s = std::numeric_limits<double>::quiet_NaN();
        for (size_t i = 0; i < recent_count_; ++i) {
          if (!shows(recent_cmd_[i])) continue;
          while (i + 1 < recent_count_ && shows(recent_cmd_[i + 1])) ++i;
          sent_s = recent_sent_s_[i];
          break;
        }
        const double t1 = in.sample_time_s;
        const CommandSwitch sw = command_switch(t1 - dt_pred, t1, sent_s, in.plant_time_margin_s,
                                                ph_.params().sensor.period_s, ph_.params().plant.step_s);
        if (sw.known) {
          est_->predict_switch_at(dt_pred, sw.at_s, sw.var_s2, before, after);
          ++c_.switch_times_known;
        } else {
          est_->predict_switch(dt_pred, before, after);
        }
      }
      est_input_end_ = after;
      have_est_input_end_ = true;
    } else if (known && dt_pred > 0.0) {
      est_->predict(dt_pred, applied);
      est_input_end_ = applied;
      have_est_input_end_ = true;
    }
    est_at_sample_ = reading;
    if (reading) est_sample_counter_ = sample_mod;
    // An actuator that did not do what was commanded makes the prediction, not the sensor,
    // doubtful: once per isolation the first disagreeing sample after such a doubt widens P
    // (Estimator::reacquire) as after an outage, and the recovery count proceeds.
    if (disagree) actuator_doubt_ = true;
    if (last_fdi_.health == SensorHealth::Isolated && actuator_doubt_ && !doubt_reacquired_ && reading &&
        !disagree && !est_->test(z).consistent) {
      est_->reacquire(z);
      doubt_reacquired_ = true;
    }
    FdiOutput o = fdi_.step(est_->test(z), est_->sigma_theta_rad(), coast_bound_rad());
    if (o.recovered_now || (o.health != SensorHealth::Isolated && !disagree)) {
      actuator_doubt_ = false;
      doubt_reacquired_ = false;
    }
    if (o.reacquire) est_->reacquire(z);
    if (o.use_sample) used = est_->update(z).status == UpdateStatus::Accepted;
    // Last resort (see the header): samples within a jump's tolerance of the prediction.
    const InnovationTest lr_test = est_->test(z);
    const bool near_prediction = h.checks_passed && reading && lr_test.dof > 0 &&
                                 std::fabs(lr_test.innovation_theta_rad) <= lim_.jump_tol_rad;
    lr_streak_ = near_prediction ? lr_streak_ + 1 : 0;
    const uint32_t lr_need = std::max<uint32_t>(1, tune.fdi_recover_samples);
    if (o.decision == FdiDecision::Safe && reading &&
        (est_->diverged() ? consistent_checks_ >= lr_need : lr_streak_ >= lr_need)) {
      est_.emplace(ph_, tune, est_->time_s(), Estimator::initial_state(ph_, z));
      fdi_ = FaultMonitor(tune);
      o = FdiOutput{};
      used = true;
      ++c_.estimator_restarts;
    }
    if (o.decision == FdiDecision::Safe && last_fdi_.decision != FdiDecision::Safe) {
      ++c_.fdi_safe_entries;
    }
    if (reading) {
      est_snap_ = est_->snapshot();
      snap_input_end_ = est_input_end_;
      snap_have_input_end_ = have_est_input_end_;
      coast_points_n_ = 0;
    } else if (dt_s > 0.0) {
      CoastPoint& p = coast_points_[coast_points_next_];
      p.coasted_s = est_->time_s() - est_sample_time_s_;
      p.snap = est_->snapshot();
      p.input_end = est_input_end_;
      p.have_input_end = have_est_input_end_;
      coast_points_next_ = (coast_points_next_ + 1) % kCoastPoints;
      if (coast_points_n_ < kCoastPoints) ++coast_points_n_;
    }
    last_fdi_ = o;
    decision = o.decision;
  }
  h.used = used;
  h.fdi = est_ ? decision : FdiDecision::Estimate;
  if (safe_fault(h)) {
    healthy_streak_ = 0;
  } else if (used) {
    ++healthy_streak_;
  }
  if (!est_) return;
  have_good_ = true;
  good_x_ = est_->estimate();
  good_sample_time_s_ = est_->time_s();
}

void Controller::rewind_coast(double elapsed_s) {
  const double eps_s = 1e-9 * period_s_;
  for (size_t k = 0; k < coast_points_n_; ++k) {  // newest first
    const CoastPoint& p = coast_points_[(coast_points_next_ + kCoastPoints - 1 - k) % kCoastPoints];
    if (p.coasted_s <= elapsed_s + eps_s) {
      est_->restore(p.snap);
      est_coasted_s_ = p.coasted_s;
      est_input_end_ = p.input_end;
      have_est_input_end_ = p.have_input_end;
      return;
    }
  }
  est_->restore(*est_snap_);
  est_coasted_s_ = 0.0;
  est_input_end_ = snap_input_end_;
  have_est_input_end_ = snap_have_input_end_;
}

double Controller::law_amplification(double wn_rad_s) const {
  // |d theta2ddot / d theta2| at rest at the target with its equilibrium resistance.
  const ResistorInput u = hold_command();
  const double h = 1e-6;
  const double fp = ph_.derivatives(0.0, TetherState{target_rad_ + h, 0.0}, u).rate_rad_s;
  const double fm = ph_.derivatives(0.0, TetherState{target_rad_ - h, 0.0}, u).rate_rad_s;
  const double stiffness = std::fabs(fp - fm) / (2.0 * h);
  const double a = stiffness / (wn_rad_s * wn_rad_s);
  return std::isfinite(a) ? std::max(1.0, a) : 1.0;
}

void Controller::update_law_amplifications() {
  amp_law_ = law_amplification(wn_rad_s_);
  amp_track_ = law_amplification(mt_cfg_.gains.wn_rad_s);
}

double Controller::coast_bound_rad() const {
  const double bound = ph_.params().estimator.fdi_coast_sigma_theta_rad;
  if (law_ != Law::MinTime || mode_ != Mode::Maneuver || !tracker_.has_plan()) return bound;
  return bound * amp_law_ / amp_track_;
}

const Controller::ActuatorReport* Controller::report_for(uint8_t sample) const {
  // Only a recent report: the counter wraps every 256 samples.
  const double max_age_s = 2.0 * static_cast<double>(kActuatorReports) * period_s_;
  for (const ActuatorReport& r : reports_) {
    if (r.valid && r.sample == sample && t_s_ - r.ctrl_time_s <= max_age_s) return &r;
  }
  return nullptr;
}

void Controller::estimator_record(ControllerOutput& out, const CycleHealth& h, double dt_s) {
  out.estimator_running = true;
  out.estimating = h.fdi == FdiDecision::Estimate;
  out.coasting = h.fdi == FdiDecision::Coast;
  out.sensor_health = last_fdi_.health;
  const EstimatorState x = est_->state();
  out.theta_hat_rad = x.theta_rad;
  out.rate_hat_rad_s = x.rate_rad_s;
  out.sigma_theta_rad = est_->sigma_theta_rad();
  out.bias_hat_rad = x.bias_rad;
  out.res_i_hat_ohm = x.res_i_ohm;
  out.torque_scale_hat = x.torque_scale;
  if (out.coasting) {
    ++c_.coast_cycles;
    c_.coast_s += dt_s;
  }
}

RequestResult Controller::request(const OperatorRequest& r) {
  const auto reject = [this](RequestResult why) {
    ++c_.requests_rejected;
    return why;
  };
  if (r.mode == ModeRequest::None && !r.set_target && !r.set_gains && !r.set_law) {
    return reject(RequestResult::Empty);
  }
  const auto mode_value = static_cast<uint8_t>(r.mode);
  if (mode_value > static_cast<uint8_t>(ModeRequest::Safe)) return reject(RequestResult::BadMode);
  if (r.set_law && static_cast<uint8_t>(r.law) > static_cast<uint8_t>(Law::MinTime)) {
    return reject(RequestResult::BadMode);
  }
  TargetCheck tc;
  if (r.set_target) {
    tc = check_target(ph_, r.target_rad);
    if (!tc.ok) return reject(RequestResult::BadTarget);
  }
  if (r.set_gains && !check_gains(r.wn_rad_s, r.zeta)) return reject(RequestResult::BadGains);
  if (r.set_law && r.law != law_ && mode_ == Mode::Maneuver && !r.set_target) {
    ++c_.law_requests_refused;
    return reject(RequestResult::LawInManeuver);
  }

  // All parts valid: apply atomically.
  if (r.set_target) {
    target_rad_ = r.target_rad;
    target_res_u_ohm_ = tc.res_u_ohm;
  }
  if (r.set_target || r.set_gains) {
    have_plan_ = false;
    plan_pending_ = false;
  }
  if (r.set_target || (r.set_law && r.law != law_)) {
    tracker_.reset();
    mt_plan_pending_ = true;
  }
  if (r.set_law) law_ = r.law;
  if (r.set_gains) {
    wn_rad_s_ = r.wn_rad_s;
    zeta_ = r.zeta;
    gains_ = ControlGains::from(zeta_, wn_rad_s_);
  }
  if (r.set_target || r.set_gains) update_law_amplifications();
  if (r.mode != ModeRequest::None) {
    Mode wanted = Mode::Standby;
    if (r.mode == ModeRequest::Hold) wanted = Mode::Hold;
    if (r.mode == ModeRequest::Maneuver) wanted = Mode::Maneuver;
    if (r.mode == ModeRequest::Safe) {
      if (mode_ != Mode::Safe) resume_mode_ = (mode_ == Mode::Boot) ? Mode::Standby : mode_;
      pending_ = ModeRequest::None;
      enter(Mode::Safe);
      manual_safe_ = true;
    } else if (mode_ == Mode::Boot) {
      pending_ = r.mode;
    } else if (mode_ == Mode::Safe) {
      manual_safe_ = false;
      resume_mode_ = wanted;
      // MANEUVER: the next cycle's recovery, through the gate, with that cycle's sample.
      if ((prev_faults_ & kSafeFaults) == 0 && healthy_streak_ >= lim_.recover_cycles &&
          wanted != Mode::Maneuver) {
        enter(wanted);
      }
    } else if (wanted == Mode::Maneuver) {
      // From STANDBY or HOLD: the next cycle enters it through the gate with that cycle's
      // sample (the reference is planned from the very sample the gate checked), else the
      // request stays remembered and is retried every cycle. In MANEUVER: no change.
      pending_ = mode_ == Mode::Maneuver ? ModeRequest::None : ModeRequest::Maneuver;
    } else {
      pending_ = ModeRequest::None;
      enter(wanted);
    }
  }
  ++c_.requests_accepted;
  return RequestResult::Accepted;
}

}  // namespace tether::fw
