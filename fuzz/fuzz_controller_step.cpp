// libFuzzer target: Controller::step with every SensedInput field from the input (samples,
// E2E counts, plant telemetry for the actuator check, foreign frames, stall, liveness), odd
// values included (NaN, inf, out of range), and odd dt; operator requests now and then.
// Input: records of 1 op byte + payload (fuzz_input.hpp Cursor; ends when the input does):
//   op % 4 == 0..2: one step; the op's high bits say which fields are odd
//   op % 4 == 3:    an operator request (mode byte, target raw, flags)
// Oracles (firmware/controller.hpp): the mode is a valid Mode; a setpoint, when valid, is open
// circuit or finite in [0, res_u_max]; fault_flags use only the defined bits; a cycle with a
// SAFE fault in STANDBY/HOLD/MANEUVER ends in SAFE (with the estimator running, the default,
// the sensor faults and a lost heartbeat are no longer SAFE faults: the FDI decides); controller time never decreases and stays
// finite; counters never decrease; MANEUVER is only ever entered through the gate (in a step,
// from any mode; a request never enters it): the last used sample's (with the estimator: the
// estimate's) rate is within
// resume_rate_max_rad_s and, for a target inside the resume set, plan_resume finds a reference
// from that sample (inside the set widened to the sample), which the entering step tracks.
// The real-time prediction's inputs (command_timing_unknown, the actuator report's sample
// counter, matching or not) are drawn too.
// fuzz-link: tether_fw
#include <cmath>

#include "can/codec/messages.hpp"
#include "common/params.hpp"
#include "common/physics.hpp"
#include "firmware/controller.hpp"
#include "fuzz/codec_fuzz.hpp"
#include "fuzz/fuzz_input.hpp"

using namespace tether;
using namespace tether::fw;
using tether::fuzz::Cursor;
using tether::fuzz::odd_value;
using tether::fuzz::scaled;

namespace {

Params fuzz_params() {
  Params p{};
  p.controller.period_s = 10.0;
  return p;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const Params params = fuzz_params();
  static const Physics ph(params);
  Controller ctl(ph, SafetyParams{}, ModeRequest::Maneuver);
  const double res_max = params.actuator.res_u_max_ohm;
  constexpr uint16_t kDefined = static_cast<uint16_t>((1u << kFaultBitCount) - 1u);
  Cursor in{data, size};
  double last_time = 0.0;
  uint64_t last_cycles = 0, last_used = 0;
  double sample_t = 0.0;
  uint32_t sample_counter = 0;
  const SafetyParams lim{};
  const double lo = deg_to_rad(lim.resume_theta_min_deg), hi = deg_to_rad(lim.resume_theta_max_deg);
  bool have_good = false;
  TetherState good{};  // the last sample the controller used
  // The gate, computed here from the outside: may MANEUVER be entered now?
  auto gate_passes = [&] {
    if (!have_good || !(std::fabs(good.rate_rad_s) <= lim.resume_rate_max_rad_s)) return false;
    const double target = ctl.target_rad();
    if (!(target >= lo && target <= hi)) return true;
    // The set, widened to the sample when it lies outside (firmware/controller.hpp).
    return plan_resume(good, target, ctl.wn_rad_s(), lim.resume_wn_max_factor * ctl.wn_rad_s(),
                       std::fmin(lo, good.theta_rad), std::fmax(hi, good.theta_rad))
        .ok;
  };
  auto target_in_set = [&] { return ctl.target_rad() >= lo && ctl.target_rad() <= hi; };
  for (int guard = 0; guard < 4096; ++guard) {
    uint8_t op = 0;
    if (!in.get(op)) break;
    if (op % 4 == 3) {
      uint8_t mode = 0, flags = 0;
      uint32_t raw = 0;
      if (!in.get(mode) || !in.get(raw) || !in.get(flags)) break;
      OperatorRequest r;
      r.mode = static_cast<ModeRequest>(mode % 6);
      r.set_target = (flags & 1) != 0;
      r.target_rad = odd_value(flags >> 1, raw, -3.2, 3.2);
      const Mode before_request = ctl.mode();
      ctl.request(r);
      // A request never enters MANEUVER itself: the next step does, through the gate.
      can::fuzz::require(before_request == Mode::Maneuver || ctl.mode() != Mode::Maneuver);
      continue;
    }
    uint32_t a = 0, b = 0, c = 0;
    uint8_t sel = 0, misc = 0;
    if (!in.get(a) || !in.get(b) || !in.get(c) || !in.get(sel) || !in.get(misc)) break;
    SensedInput s;
    s.has_sample = (misc & 1) != 0;
    if (s.has_sample) ++sample_counter;
    s.sample_counter = sample_counter;
    s.command_timing_unknown = (sel & 0x08) != 0;
    s.actuator_sample_counter = static_cast<uint8_t>((sel & 0x10) ? b : sample_counter);
    sample_t += (misc & 2) ? 10.0 : 0.0;
    s.sample_time_s = (op & 0x10) ? odd_value(sel, c, -10.0, 1e6) : sample_t;
    s.x.theta_rad = (op & 0x20) ? odd_value(sel >> 3, a, -3.2, 3.2) : scaled(a, -3.1, 3.1);
    s.x.rate_rad_s = (op & 0x40) ? odd_value(sel >> 5, b, -0.02, 0.02) : scaled(b, -3e-4, 3e-4);
    s.e2e_rejected = (misc & 4) ? 1u : 0u;
    s.e2e_sequence = (misc & 8) ? 2u : 0u;
    s.invalid_frames = (op & 0x80) && (misc & 0x10) ? 1u : 0u;
    s.plant_alive = (misc & 0x20) == 0;
    s.has_actuator = (misc & 0x40) != 0;
    s.res_applied_ohm = (op & 0x80) ? odd_value(sel, c, 0.0, 2.0 * res_max) : scaled(c, 0.0, res_max);
    s.open_circuit = (sel & 1) != 0;
    s.setpoint_lost = (sel & 2) != 0;
    s.foreign_frames = (misc & 0x80) ? (c & 0xFF) : 0u;
    s.stalled = (sel & 4) != 0 && (misc & 0x80) != 0;
    const double dt = (op & 0x08) ? odd_value(sel, c, -10.0, 1000.0) : 10.0;
    const Mode before = ctl.mode();
    const ControllerOutput o = ctl.step(s, dt);
    if (o.estimator_running) {  // the gate acts on the estimate (firmware/controller.hpp)
      have_good = true;
      good = TetherState{o.theta_hat_rad, o.rate_hat_rad_s};
    } else if (o.sample_used) {
      have_good = true;
      good = s.x;
    }
    if (before != Mode::Maneuver && o.mode == Mode::Maneuver) {
      can::fuzz::require(gate_passes());
      if (target_in_set()) can::fuzz::require(o.tracking_reference);
    }
    can::fuzz::require(static_cast<uint8_t>(o.mode) <= static_cast<uint8_t>(Mode::Safe));
    if (o.setpoint_valid) can::fuzz::require(setpoint_in_range(o.command, res_max));
    can::fuzz::require((o.fault_flags & ~kDefined) == 0);
    const uint16_t safe_mask = ctl.estimator() != nullptr
                                   ? static_cast<uint16_t>(kSafeFaults & ~kSensorFaults & ~kFaultHeartbeat)
                                   : kSafeFaults;
    if ((o.fault_flags & safe_mask) != 0 &&
        (before == Mode::Standby || before == Mode::Hold || before == Mode::Maneuver)) {
      can::fuzz::require(o.mode == Mode::Safe);
    }
    can::fuzz::require(std::isfinite(o.time_s) && o.time_s >= last_time);
    last_time = o.time_s;
    const ControllerCounters& k = ctl.counters();
    can::fuzz::require(k.cycles == last_cycles + 1 && k.samples_used >= last_used);
    last_cycles = k.cycles;
    last_used = k.samples_used;
  }
  return 0;
}
