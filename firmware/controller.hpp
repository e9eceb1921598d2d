// Flight controller core of tether-fw: mode logic, sensor plausibility checks, fault detection
// and the Eq. 13 control law with an output guard. Pure: no clock, no I/O, no heap in step().
//
// Modes (Mode):
//   BOOT      no sensor sample accepted yet. No setpoint is sent (the plant holds its initial
//             resistance). Leaves to STANDBY on the first healthy sample.
//   STANDBY   outputs frozen: re-sends the last command if there was one, else sends nothing.
//             Goes to the requested mode (operator, or the initial --mode) on the next cycle
//             (MANEUVER only through the gate below; until then it stays in STANDBY).
//   HOLD      commands Res_u* = equilibrium resistance of the target (inverse of Eq. 11):
//             the target is a stable equilibrium, reached by natural damping (months).
//   MANEUVER  Eq. 13 (feedback linearisation, closed loop e'' + 2 zeta wn e' + wn^2 e = 0,
//             K1 = 2 zeta wn, K2 = wn^2), saturated as common/control.hpp says; the unclamped
//             value and the saturation kind are reported; saturated time is counted.
//   SAFE      commands Res_u* of the current target (no sensor data needed), so the target
//             stays a stable equilibrium. In a cycle whose sample passed every check (no
//             sensor fault: e.g. an actuator fault, or the healthy cycles before a resume) it
//             adds damping instead: theta2ddot_des = f(theta2, theta2dot, Res_u*) -
//             safe_damping_per_s * theta2dot, solved for the conductance 1/(Res_u + Res_i)
//             (theta2ddot is affine in it) and projected onto what a passive resistor can do
//             ([0, 1/Res_i]; below 1/(Res_max + Res_i): open circuit; unlike Eq. 13's clamp,
//             a request for negative current gives zero current, not the maximum); at rest
//             this is exactly Res_u*, in motion it brakes the swing
//             wherever the torque can (a tether left swinging fast by an open circuit is
//             slowed within ~1000 s instead of tumbling). Entered automatically on any fault (below) from
//             STANDBY/HOLD/MANEUVER ("auto SAFE"): returns to the mode it came from after
//             `recover_cycles` consecutive healthy samples. Entered by an operator request
//             ("manual SAFE"): stays until the operator requests another mode.
//
// Faults (FaultBit), evaluated every cycle, with their detection latency in control cycles
// (cycle = one call of step(); defaults: period 1 s, stale 3, recover 10):
//   kFaultInvalid   NaN/inf theta, rate or time; |theta| > pi; |rate| > rate_limit_rad_s;
//                   negative sample time; or a sensor frame the codec refused as OUT_OF_RANGE
//                   (a NaN or out-of-range reading on the wire).  -> detected in the cycle that
//                   receives the sample (latency 1 cycle); the sample is not used.
//   kFaultTime      sample time not increasing (backwards or equal with a new counter), or
//                   jumping ahead of the controller's own elapsed simulation time by more than
//                   time_jump_cycles periods (30: scheduling delays of either process at high
//                   time scales are not faults; a restarted or forged clock is). -> 1 cycle.
//   kFaultJump      theta inconsistent with the rates: |wrap(theta_k - theta_{k-1}
//                   - (rate_k + rate_{k-1})/2 dt)| > jump_tol_rad (checked when
//                   dt <= jump_check_max_cycles periods).                    -> latency 1 cycle.
//   kFaultE2e       a sensor frame rejected as corrupt by E2E (wrong CRC, wrong length) in this
//                   cycle.                                                   -> latency 1 cycle.
//   kFaultStale     no healthy sample for stale_cycles * period_s of simulation time
//                   (lost sensor frames, dropout, frozen plant in real time). -> latency
//                   stale_cycles cycles after the last healthy sample (3 by default).
//   kFaultHeartbeat the node reports the plant's heartbeat lost, or a plant restart (heartbeat
//                   state BootUp / uptime going back). Heartbeats are the one WALL time signal
//                   of the rig (docs/rig.md: 1 Hz wall so that liveness is visible while sim
//                   time stands still, e.g. in lockstep), so their timeout is wall time, evaluated by
//                   FwNode (3.5 s wall by default); the controller reacts in the cycle it is
//                   told (latency 1 cycle after the node's timeout; a restart: 1 cycle).
//   kFaultActuator  the plant's telemetry (PlantElectrical + PlantActuator, one report per
//                   sample) disagrees with what was commanded: setpoint_lost raised by the plant
//                   (no valid setpoint for actuator.setpoint_timeout_s: dropped setpoint frames),
//                   the circuit open while no recent command was open, or res_applied_ohm
//                   farther than max(actuator_tol_ohm, actuator_tol_frac * cmd) + slew * period
//                   from every one of the last kRecentCommands commands (the plant applies a
//                   setpoint on receipt, so its report lags by one or two cycles). Raised when
//                   actuator_mismatch_cycles consecutive reports disagree (resistor stuck at a
//                   value, stuck open, setpoints not arriving).  -> latency
//                   actuator_mismatch_cycles cycles (2 by default); stays while reports
//                   disagree (in SAFE too), so recovery waits for the actuator to follow again.
//   kFaultFrozen    the reading did not move (|theta_k - theta_{k-1}| < frozen_theta_eps_rad,
//                   half a wire LSB) although the rates say it should have moved by at least
//                   frozen_min_motion_rad (10 LSB): a sensor stuck at its last reading. A tether
//                   at rest cannot show it (documented: undetectable there, and harmless).
//                                                                            -> latency 1 cycle.
// Advisory bits (reported in the status frame and counted, but no SAFE on their own):
//   kFaultSequence  sensor frames rejected as repeated or out of sequence (duplicates, replays,
//                   several consecutive frames lost). Their data is never used; if no good data
//                   follows, kFaultStale takes over.                         -> latency 1 cycle.
//   kFaultGuard     the output guard replaced a non-finite or out-of-range command (should
//                   never happen; counted in guard_trips); the replacement is Res_u* of the
//                   target.                                                  -> same cycle.
//   kFaultForeign   frames on identifiers below 0x100 arrived (none is defined; on a real bus
//                   they win arbitration over every rig frame: a babbling node). Counted per
//                   cycle by the node. On CAN a flood that starves the rig frames also shows as
//                   kFaultStale / kFaultHeartbeat.                           -> latency 1 cycle.
//   kFaultStall     the controller's own process did not run for longer than its stall limit
//                   (tether-fw: max(1 s, 3 periods) of wall time between two loop iterations:
//                   SIGSTOP, a debugger, a host freeze). In lockstep simulation time stands
//                   still meanwhile, so nothing else shows it.   -> the first cycle after it.
// After a kFaultJump, or a kFaultTime with the time going back or standing still, the offending
// sample becomes the new reference (a plant restart or a bias step is one event, not a
// permanent fault); invalid samples never do. A sample time AHEAD by more than time_jump_cycles
// (a forged or corrupted clock) is not a reference: the next samples are checked against the
// last plausible one, so a forged far-future time is one time fault (SAFE, then recovery), its
// time is not accepted (ControllerOutput::sample_time_plausible false: it moves neither the
// lockstep step nor the run's end) and the genuine samples after it are plausible again. Only
// when time_jump_confirm_samples consecutive samples agree with the new clock (each ahead of
// the one before by a plausible amount) does it become the reference (counted in
// time_rereferences; the samples before are time faults), so a plant whose clock really moved
// ahead is followed, one forged frame or a burst of equal forged times is not.
// Undetectable by design: a sensor bias or a value stuck at a plausible equilibrium, whose
// samples are self-consistent (documented in the fault campaign with its cost in angle error).
//
// The MANEUVER gate (every entry into MANEUVER, from any mode: SAFE -> MANEUVER automatic or by
// the operator, STANDBY or HOLD -> MANEUVER by request or the initial --mode, and so after a
// restart): a tether swinging after a SAFE, or left swinging in HOLD, can be far from rest;
// Eq. 13 towards the fixed target from that state can overshoot past 0 deg, where the law is
// singular. The controller therefore enters MANEUVER only when the last healthy sample's rate is
// below resume_rate_max_rad_s and plan_resume (below) finds a reference that stays inside the
// resume set, widened to the sample when the sample lies outside it (the reference never goes
// nearer a singular angle than the set's edge or the tether already is: Fig. 7 starts at rest at
// -176 deg), then tracks that reference (from rest with zeta = 1 it is the nominal Eq. 13
// trajectory). Otherwise the current mode is kept (SAFE, or STANDBY/HOLD with
// the MANEUVER request remembered) and the gate is tried again every cycle (counted in
// resume_deferred_cycles). The gate is only ever evaluated inside step(), on that cycle's
// sample, which the reference is planned from: an operator's MANEUVER request (request()) takes
// effect in the next step(). A target outside the resume set (allowed by check_target) is entered
// after the rate check with plain Eq. 13.
// Not covered: a tether that tumbles (e.g. after an undetected open-circuit actuator) is only
// resumed while it passes through the set, and Eq. 13 cannot brake it from there.
// A new target or new gains drop the reference (plain Eq. 13 towards the new target).
// The law in MANEUVER (Law, from controller.law, changed by request()): Eq13 as above, or
// MinTime: the minimum-time plan of common/plan.hpp, computed from the last healthy sample on
// every entry into MANEUVER (so after every SAFE), on a new target or law, and when the angle
// drifts more than controller.replan_deg from the plan, or for a corrected model when the
// electrodynamic scale the samples show is off by more than controller.track_scale_tol
// (MinTimeTracker, MinTimeConfig::scale_tol); tracked by feedforward
// of the planned conductance plus regularized feedback on the state error (tracking_law), never
// outside [0, res_u_max]. Planning is sliced (MinTimeConfig::sliced, common/plan.hpp): an event
// begins a PlanJob and each following step() runs one slice of it (one switching structure's
// shooting, a few hundred microseconds to about a millisecond of CPU; kPlanSlices cycles per
// plan), so no cycle carries a whole plan. Until the first plan is ready the controller holds
// the start's equilibrium resistance (the tether stays at rest; the plan then starts when it is
// ready), during a re-plan it flies the old plan. Deterministic: lockstep and real time give the
// same commands for the same samples. The worst execution time per cycle stays in the status
// frame (ControllerLoop). When no plan exists the cycle falls back to Eq. 13 (counted in
// mintime_plan_failures; the first plan is retried after kReplanRetryS of sample time), except
// where the request was valid but no plan reaches the target from the state (a tether left
// swinging or tumbling): then the tracker detumbles (detumble_law, common/plan.hpp: the
// conductance that takes libration energy out fastest) and plans again every kReplanRetryS.
// Blind hold (min-time law only, MANEUVER and SAFE): while no actuator report has arrived for
// controller.track_blind_cycles periods (default 30: 300 s at 10 s periods; a partition, a
// frozen plant in real time), the controller cannot
// know which of its commands the plant applies, and the plant holds the last one it received;
// the law then repeats its last command instead of flying the plan (or SAFE's damping) blind,
// so that the estimator's prediction, which propagates the commands sent, follows what the
// plant really does (flying a brake the plant never got predicted the tether at rest on the
// target while it tumbled, and its returning samples were never trusted again). When reports
// return the tracker plans afresh from the estimated state (a detumble first where no plan
// reaches the target from it).
// Output contract (checked by the guard on every cycle, whatever the input): when
// setpoint_valid, the command is open circuit or a finite res_u_ohm in [0, res_u_max_ohm].
// All timeouts are simulation time: step(in, dt_s) advances the controller's clock by dt_s,
// the simulation time that elapsed since the previous step (period_s times 1 + missed cycles).
//
// The estimator (estimator.enabled = 1, the default; 0 = everything above acts on the raw
// sample and the sensor checks above send to SAFE, as before). With it the sensor checks above
// are still evaluated and reported with the same latencies, but they no longer lead to SAFE.
// Each cycle, after fault evaluation and before the mode transition:
//   start     the Estimator (firmware/estimator.hpp) starts at the first sample that passed
//             the checks, from that sample (bias 0, the model's Res_i).
//   predict   by the sample-time step since the last sample (the controller's dt_s while no
//             sample arrives; a plant clock that stood still is never predicted backwards; one
//             cycle predicts at most Estimator::kMaxPredictS = 1 h, a longer gap, a clock far
//             ahead or an absurd dt_s, is cut there and counted in estimator_long_gaps: the
//             filter's time then lags the plant's, which the time-invariant circular model does
//             not mind and the innovation test of the next sample judges), with
//             the resistance applied over it: the last command sent, or, while the plant's
//             actuator reports disagree with the commands (a stuck or open resistor, setpoints
//             lost: actuator_mismatch streak > 0), the last report (so a stuck or open resistor
//             is what the filter propagates). Not the report of every cycle: in lockstep a report
//             may arrive a cycle late, which would make the run depend on frame timing.
//             Real time (SensedInput::command_timing_unknown, set by tether-fw without
//             --lockstep): a command reaches the plant when the bus delivers it, so over the
//             interval from the filter's last sample k to this sample k' the plant applied
//             what it reported at sample k (before) and, from an unknown instant on, what it
//             reports at k' (after). The reports are tied to their samples by the counter they
//             carry (actuator_sample_counter = sensor counter mod 256; the last
//             kActuatorReports are kept, so a report that arrives a cycle after its sample still
//             counts). before: the report of sample k, else the input the previous interval
//             ended with; after: the report of sample k', else the last command sent (or the
//             last report when none was sent). The interval is predicted with
//             Estimator::predict_switch_at at the switch's instant from command_switch (the
//             plant acts on a setpoint from the start of the plant step in which it arrived;
//             the arrival is bounded by the departure of the newest command that the report at
//             k' shows (within kReportMatchOhm), SensedInput::
//             plant_time_s, and plant_time_margin_s after it; an arrival that may fall in either
//             of two steps gives the mean instant and its variance as input noise), or, when
//             the departure is not known (no plant time, or it left outside the interval), with
//             Estimator::predict_switch (switch at mid-interval, the switching time's
//             uncertainty as input noise; before the known instant the timing's error leaked
//             into Res_i and b: the campaign's real-time baseline ended 0.083 deg off, Res_i
//             43.653 Ohm against 43.608; now 0.004 deg, as lockstep). A single predict when
//             before = after; also while
//             the actuator disagrees (the reports are then the truth at both ends). Without
//             the sample (coasting): as in lockstep. This covers
//             the first setpoint that reaches the plant cycles after MANEUVER began (the plant
//             reports its old resistance until then) and commands applied a cycle late.
//   test      the sample is handed to the FaultMonitor (firmware/fdi.hpp) unless it is invalid
//             (kFaultInvalid), its time is implausible (kFaultTime) or none arrived: then it is
//             a missing sample. The monitor's use_sample decides Estimator::update; its
//             reacquire Estimator::reacquire.
//   act       every law (Eq. 13, the resume reference, the minimum-time tracker, the MANEUVER
//             gate) and SAFE's damping act on the estimate (theta2 with the bias removed,
//             theta2dot) instead of the sample: the estimate replaces the last healthy sample.
//             With estimator.law_res_i = 1 (default) Eq. 13 and the resume reference subtract the
//             estimated Res_i instead of the model's: the law's total resistance
//             Res_u + Res_i = (term1 + term2) / (term3 + term4) is kept and the actuator mapping
//             of common/control.hpp is redone with Res_u = total - Res_i_hat (so a truth tether
//             hotter or longer than the model gets the current the law asks for).
//             With estimator.torque_scale = 1 (default 0) the ED terms of Eq. 13 (term1 and
//             term2, the model's B^2 L / m_c coefficient) are multiplied by the estimated k_ed
//             (firmware/estimator.hpp, "Torque scale"): total = k_ed (term1 + term2) /
//             (term3 + term4), Res_u = total - Res_i_hat (Res_i_hat the model's when law_res_i
//             = 0). The minimum-time tracker and SAFE's equilibrium resistance keep the model's.
// Modes with the estimator: the sensor faults (kSensorFaults) and a lost plant heartbeat are
// still detected and reported, but they no longer send the controller to SAFE: the FDI decides.
//   Estimate  (sensor Trusted or Suspect) the law acts on the estimate;
//   Coast     (sensor Isolated, sigma(theta2) <= estimator.fdi_coast_sigma_theta_rad) the mode
//             stays (MANEUVER keeps flying the maneuver on the prediction, open loop);
//   Safe      (sigma passed the bound) auto SAFE, with the damping on the estimate; latched
//             until the sensor is trusted again, then recover_cycles trusted samples and the gate.
// Actuator doubt: when the actuator reports disagreed with the commands (a stuck resistor) the
// prediction itself was off; once the actuator follows again, the first sample that the
// isolated sensor gives and that disagrees with the prediction widens P (Estimator::reacquire,
// once per isolation, as after an outage), so the recovery count can run (30 samples).
// A plant restart (heartbeat restart; the filter restarts from the next good sample) and
// actuator faults stay SAFE faults; a time fault is a missing sample. A healthy sample (for recover_cycles, the gate) is one the FDI used.
// Last resort (a healthy sensor against a prediction gone wrong by an unmodelled effect, e.g.
// the thermal truth tether's Res_i heating faster than res_i_walk: the sensor isolated as
// Inconsistent, the coast run out): in FDI Safe, once estimator.fdi_recover_samples consecutive
// samples passed every threshold check AND each one's angle innovation was within
// safety.jump_tol_rad (5 deg: what the threshold checks themselves call continuous motion, not a
// jump) of the prediction, the filter restarts from the sample (counted in estimator_restarts)
// and the sensor is trusted again; the only jump of the estimate, and only after SAFE. With a
// diverged filter (a non-finite step, which the guards exclude) the threshold checks alone.
// A sample farther from the prediction is never trusted by it: a stuck sensor, a value stuck at
// a plausible angle away from the tether or a bias that does not clear passes the threshold
// checks (the old rule restarted from such a sample: the min-time campaign's sensor-stuck flew
// 45 deg off on the stuck -60 deg), so the controller stays in SAFE (damping on the estimate)
// until the samples agree with the prediction again and the normal recovery count trusts them.
// Not covered: a stuck or biased reading within 5 deg of the prediction is still re-acquired.
// A plant restarted to another state is the heartbeat's restart (the filter restarts from the
// next good sample); a prediction gone stale by a dropout, a stopped plant or an actuator that
// did not follow is widened once per isolation (Estimator::reacquire, "Actuator doubt",
// firmware/fdi.hpp).
// Coast bound per law: fdi_coast_sigma_theta_rad is set for Eq. 13 (common/params.hpp): near
// the target a persistent estimate error d becomes a steady offset of A d, the law's
// amplification
//   A(wn) = max(1, k / wn^2),  k = |d theta2ddot / d theta2| at rest at the target with its
//   equilibrium resistance (2.49e-6 s^-2 at -14.08 deg: the gravity gradient's 3 omega^2 cos(2 theta)
//   = 2.34e-6 and the electrodynamic term), A = 86.2 for Eq. 13's wn = 1.7e-4 rad/s (the
//   bound 0.05 deg then allows A d = 4.3 deg; tests/firmware/estimator_test.cpp: ~80 d). The
// minimum-time tracker closes its loop at controller.track_wn_rad_s (5e-3 rad/s: k / wn^2 =
// 0.10, A = 1: the offset is the error itself), so while it flies a plan (MANEUVER, law MinTime,
// a plan exists) the bound that allows the same offset is
//   bound = fdi_coast_sigma_theta_rad A(controller.wn_rad_s) / A(track_wn_rad_s)
// (4.3 deg at the defaults; Eq. 13 and every other case: the parameter itself, unchanged).
// Why the min-time arc needs it (measured, 10 s cycles, fault from 1000 s): sigma(theta2) is
// 0.010 deg at the isolation and 0.022 deg at the end of the plan's coast (2150 s); the brake
// runs at Res_u = 2.2 Ohm, where the filter's Res_i uncertainty (1.28 Ohm: Res_i is observable
// only at high current, i.e. in the first ~150 s of the plan) is 2.8 % of the circuit's 45.8 Ohm,
// so sigma(theta2) passed 0.05 deg 80 s into the brake (SAFE: 10.8 deg off the fault-free path)
// and then, at rest on the target, the libration carries the rate uncertainty the brake left
// (~3e-5 rad/s) into sigma(theta2) ~ 1.3 deg. The growth is the covariance's F (the Res_i
// coupling d theta2ddot / d Res_i = -G^2 f_G, largest at the brake's current), not the process
// noise Q (theta and rate walks add 0.003 deg and ~0.05 deg over 3000 s), so scaling Q with the
// input would only shorten the coast.
// Rewind: while no sample arrives the filter predicts the controller's dt_s per cycle (coast);
// when the next reading's time is behind the coasted prediction (elapsed sample time < time
// coasted: the controller ran cycles in which the plant's clock did not advance, e.g. lockstep
// cycles answered to forged SensorTime frames; or, in real time, samples that now arrive later
// than before the coast: a bus delay), the filter is put back to the newest point of the coast
// not past the reading (the state after each of the coast's last kCoastPoints cycles is kept,
// with the input it ended on; older than those, or none: the state after the last reading; no
// update happens while coasting, so nothing learnt is lost; a widening done on the run-ahead
// prediction is dropped) and predicted from there to the sample time as any interval
// (counted in estimator_rewinds). The min-time campaign's forged-sensortime ran 20-30 s ahead
// on a 7e-4 rad/s arc: re-acquired, the Res_i estimate pulled to 145 Ohm, 0.54 deg off (1.80
// deg with the old last resort); with the rewind 0.000. Rewinding to the last reading alone
// predicted the whole coast again with one command: the real-time campaign's delay-sensor-20ms
// (samples 36 s late at x1800, most dropped as out of sequence) coasted 510 s, rewound 490 s
// at ~150.6 Ohm where the commands had ramped from 145.3, and the 0.02 deg this left went into
// the bias and Res_i estimates (0.105 deg off the target at the end, once in six runs).
// Check latencies with the estimator (cycles of period_s; defaults persist 3, recover 30):
//   bias step, stuck at a value, noise burst, jump, hold (frozen)  gated from the first faulty
//             sample whose innovation passes the chi-square gate; isolated (Coast) on the 3rd:
//             latency 3 cycles (hold: ~4.3 sigma_nu / (|rate| dt) + 3, see firmware/fdi.hpp);
//   NaN / out of range, dropout, stale, plant heartbeat lost  missing: Coast after 3 cycles;
//   stuck at a plausible value with zero rate, slow drift  no threshold check sees them (the
//             plausible stuck value only by the jump when it clears); the rate innovation
//             (stuck) or the growing angle innovation (drift r: ~4.3 sigma_nu / (r dt) + 3) is
//             gated: Coast (campaign: isolated, coasting 3270 s and 2080 s);
//   coast -> SAFE  when sigma(theta2) passes the bound (the law's: see "Coast bound per law")
//             with no consistent sample coming in:
//             0.05 deg, 3330 cycles of 10 s (9.25 h) of an endless dropout from 10000 s on the
//             Fig. 6 path (tests/firmware/controller_modes_test.cpp); early in a maneuver,
//             before sigma(theta2) first met the bound (0.058 deg at 5000 s), once it grew by
//             the bound above its value at the isolation (the start-up rule, firmware/fdi.hpp);
//   recovery  30 consistent samples after the fault clears, then the law uses them again.
// Cost: one Estimator predict + test + update per cycle (bench/firmware/estimator_bench.cpp).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "can/codec/messages.hpp"
#include "common/control.hpp"
#include "common/params.hpp"
#include "common/physics.hpp"
#include "common/plan.hpp"
#include "firmware/estimator.hpp"
#include "firmware/fdi.hpp"

namespace tether::fw {

enum class Mode : uint8_t { Boot = 0, Standby = 1, Hold = 2, Maneuver = 3, Safe = 4 };
// The law in MANEUVER; values are controller.law's.
enum class Law : uint8_t { Eq13 = 0, MinTime = 1 };
const char* to_string(Law l);                     // "eq13", "mintime"
bool parse_law(const char* s, Law& out);
// Operator mode requests; values are the wire values of OperatorCommand's mode field.
enum class ModeRequest : uint8_t { None = 0, Standby = 1, Hold = 2, Maneuver = 3, Safe = 4 };
const char* to_string(Mode m);  // the wire's names (can::to_string): "boot", "standby", ...
const char* to_string(ModeRequest m);
bool parse_mode_request(const char* s, ModeRequest& out);  // "hold", "maneuver", "standby", "safe"

// The domain enums carry the wire's values and print the wire's names (can/codec/messages.hpp
// defines them once), so a Mode or a Saturation goes on the wire by value.
namespace detail {
constexpr bool modes_match_the_wire() {
  return static_cast<uint8_t>(Mode::Boot) == static_cast<uint8_t>(can::ControllerMode::Boot) &&
         static_cast<uint8_t>(Mode::Standby) == static_cast<uint8_t>(can::ControllerMode::Standby) &&
         static_cast<uint8_t>(Mode::Hold) == static_cast<uint8_t>(can::ControllerMode::Hold) &&
         static_cast<uint8_t>(Mode::Maneuver) == static_cast<uint8_t>(can::ControllerMode::Maneuver) &&
         static_cast<uint8_t>(Mode::Safe) == static_cast<uint8_t>(can::ControllerMode::Safe);
}
constexpr bool saturations_match_the_wire() {
  for (uint8_t v = 0; v <= static_cast<uint8_t>(Saturation::OpenCircuit); ++v) {
    const char* wire = can::to_string(static_cast<can::SaturationCode>(v));
    if (wire == nullptr || std::string_view(to_string(static_cast<Saturation>(v))) != wire) {
      return false;
    }
  }
  return static_cast<uint8_t>(Saturation::OpenCircuit) ==
         static_cast<uint8_t>(can::SaturationCode::OpenCircuit);
}
}  // namespace detail
static_assert(detail::modes_match_the_wire(), "Mode values are ControllerMode's");
static_assert(detail::saturations_match_the_wire(), "Saturation values and names are the wire's");

// The wire's ControllerFault bits (can/codec/messages.hpp: the one definition).
enum FaultBit : uint16_t {
  kFaultStale = can::kCtlFaultStale,
  kFaultInvalid = can::kCtlFaultInvalid,
  kFaultTime = can::kCtlFaultTime,
  kFaultJump = can::kCtlFaultJump,
  kFaultE2e = can::kCtlFaultE2e,
  kFaultHeartbeat = can::kCtlFaultHeartbeat,
  kFaultSequence = can::kCtlFaultSequence,  // advisory
  kFaultGuard = can::kCtlFaultGuard,        // advisory
  kFaultActuator = can::kCtlFaultActuator,
  kFaultFrozen = can::kCtlFaultFrozen,
  kFaultForeign = can::kCtlFaultForeign,    // advisory
  kFaultStall = can::kCtlFaultStall,        // advisory
};
constexpr int kFaultBitCount = can::kControllerFaultBits;
// The faults that send the controller to SAFE and reset the healthy streak.
constexpr uint16_t kSafeFaults = kFaultStale | kFaultInvalid | kFaultTime | kFaultJump | kFaultE2e |
                                 kFaultHeartbeat | kFaultActuator | kFaultFrozen;
// The faults that say this cycle's sensor data is not to be trusted: in SAFE, a cycle with any
// of them commands plain Res_u* instead of the damping law (which needs a good sample).
constexpr uint16_t kSensorFaults =
    kFaultStale | kFaultInvalid | kFaultTime | kFaultJump | kFaultE2e | kFaultFrozen;
static_assert((kSensorFaults & ~kSafeFaults) == 0, "every sensor fault is a SAFE fault");
const char* fault_bit_name(int bit);  // "stale", "invalid", ...

// Resume reference (re-planned on every SAFE -> MANEUVER transition), critically damped:
//   r(tau) = target + (e0 + c tau) exp(-w tau),  c = v0 + w e0,  tau = t - t_resume,
//   e0 = theta - target, v0 = rate at the resume: it starts AT the measured state.
// Its only extremum for tau > 0 is at tau* = v0 / (w c) (when > 0), value
//   r* = target + (e0 + c tau*) exp(-w tau*).
// plan_resume picks the smallest w in [wn, wn_max] (geometric steps of 5 %) for which the
// start, the target and r* all lie in [lo, hi]; ok = false if none does (the controller then
// stays in SAFE). MANEUVER then tracks r with the closed loop of Eq. 13 on the tracking error
//   theta2ddot_des = r'' - K1 (theta2dot - r') - K2 (theta2 - r),
// so the commanded error dynamics never ask for an excursion outside [lo, hi] (away from the
// singular angles 0 and -180 deg). With v0 = 0 and w = wn, r is exactly the nominal error
// trajectory.
struct ResumePlan {
  bool ok = false;
  double wn_rad_s = 0.0;
  double e0_rad = 0.0;
  double v0_rad_s = 0.0;
  double extremum_rad = 0.0;  // r* (or the start when no interior extremum)
};
ResumePlan plan_resume(const TetherState& x, double target_rad, double wn_min_rad_s,
                       double wn_max_rad_s, double lo_rad, double hi_rad);
struct ReferencePoint {
  double r_rad, r_dot_rad_s, r_ddot_rad_s2;
};
ReferencePoint resume_reference(const ResumePlan& plan, double target_rad, double tau_s);

// What the node hands to the controller each cycle.

struct SensedInput {
  bool has_sample = false;        // a new, E2E-accepted, complete sensor sample since last cycle
  uint32_t sample_counter = 0;    // the plant's sample counter (for the record)
  double sample_time_s = 0.0;     // simulation time of the sample (plant clock)
  TetherState x{};                // sensed theta2 and rate
  uint32_t e2e_rejected = 0;      // sensor frames rejected as corrupt (CRC, length) since last cycle
  uint32_t e2e_sequence = 0;      // sensor frames rejected as repeated / wrong sequence
  uint32_t invalid_frames = 0;    // sensor frames with a raw value outside the signal range
                                  // (the codec's OUT_OF_RANGE: how a NaN sensor reaches us)
  bool has_actuator = false;      // a new complete plant telemetry report since last cycle
  uint8_t actuator_sample_counter = 0;  // its sample_counter: the sample (the sensor counter's
                                  //   low 8 bits) at whose instant it was taken
  double res_applied_ohm = 0.0;   //   PlantActuator: resistance the plant applies (0 when open)
  bool open_circuit = false;      //   PlantElectrical flags
  bool setpoint_lost = false;
  uint32_t foreign_frames = 0;    // frames on undefined ids below 0x100 since last cycle
  bool stalled = false;           // the caller saw its own process stalled since last cycle
  bool plant_alive = true;        // plant heartbeat within its timeout (node's wall clock)
  bool plant_restarted = false;   // restart seen in the plant heartbeat since last cycle
  // Real time: the plant's simulation time as this cycle's setpoint goes out, i.e. where the
  // plant will apply it (the node's estimate: the newest sample's time plus the wall-clock age
  // of its receive timestamp times the time scale). The minimum-time law predicts the state to
  // it (common/plan.hpp, sampled-data compensation). false in lockstep, where the plant
  // applies a setpoint at the instant of the sample it answers.
  bool has_plant_time = false;
  double plant_time_s = 0.0;
  // Real time: how much later than plant_time_s the setpoint can reach the plant (plant
  // seconds, >= 0): plant_time_s is a lower bound of that instant (it is taken before the cycle
  // runs, and the node's clock estimate never runs ahead of the plant's: fw_app.hpp PlantClock),
  // the cycle's execution, the send and the bus's delivery come on top. tether-fw gives
  // time_scale x kCommandArrivalMarginNs. Used by the estimator's switch model (below).
  double plant_time_margin_s = 0.0;
  bool command_timing_unknown = false;  // real time: the plant applies each command when the
                                  // bus delivers it, at an instant the controller does not
                                  // know (up to a cycle or more after the sample it answers);
                                  // false (lockstep): from that sample's instant on
};

// Real time: when, within the filter's interval [t0_s, t1_s] between two samples, the
// plant switched to a command that left the controller at plant time sent_s (a lower bound of
// its arrival; the arrival lies in [sent_s, sent_s + margin_s], taken as uniform there).
// The plant acts on a setpoint from the start of the plant step in which it arrived
// (plant/plant_node.hpp, "Arrival times"): its steps are plant.step_s long from every sensor
// instant k * sensor.period_s on, the last one of a sensor period cut at the next instant, so
// the grid is  g = k Ts + j h  (Ts = sensor_period_s, h = step_s, k Ts <= g < (k + 1) Ts).
// With G(t) the last grid point <= t, g1 the next one after sent_s and c(g) = g - t0_s clamped
// to [0, t1_s - t0_s]:
//   no grid point in (sent_s, sent_s + margin_s], or g1 >= t1_s (the switch was seen at t1_s,
//     so the command arrived before t1_s): at = c(G(sent_s)), var = 0;
//   else p = (g1 - sent_s) / margin_s (the chance it arrived before g1):
//     at = p c(G(sent_s)) + (1 - p) c(g1),  var = p (1 - p) (c(g1) - c(G(sent_s)))^2.
// A command that left before t0_s (sent_s <= t0_s: one that arrived after the step boundary at
// the sample t0_s, so the report at t0_s still showed the one before, or one sent again) acts
// over the whole interval (at = 0, var = 0; t0_s is a sample instant, a grid point), unless its
// window reaches a grid point after t0_s. One grid point per window: margin_s below one plant
// step. known = false (the caller keeps the mid-interval model, Estimator::predict_switch) when
// sent_s is not finite or after t1_s, the interval is empty, or a period, step or margin is not
// finite and positive (margin 0 is allowed).
struct CommandSwitch {
  bool known = false;
  double at_s = 0.0;    // from t0_s
  double var_s2 = 0.0;  // variance of the instant
};
CommandSwitch command_switch(double t0_s, double t1_s, double sent_s, double margin_s, double sensor_period_s,
                             double step_s);

struct ControllerOutput {
  Mode mode = Mode::Boot;
  bool setpoint_valid = false;       // false: send no setpoint this cycle
  ResistorInput command{};           // valid range guaranteed when setpoint_valid
  double res_u_unclamped_ohm = 0.0;  // Eq. 13 as computed in MANEUVER, else = command
  Saturation saturation = Saturation::None;
  uint16_t fault_flags = 0;          // FaultBit set in this cycle
  double target_rad = 0.0;
  double time_s = 0.0;               // controller's simulation clock after this step
  bool sample_used = false;          // this cycle's sample passed the checks
  bool sample_time_plausible = false;  // this cycle's sample time is finite, >= 0 and not ahead
                                       // of the controller's clock beyond the time-jump limit
                                       // (it may go back: a restarted plant); its reading may
                                       // still have been rejected
  uint32_t healthy_streak = 0;       // consecutive healthy samples
  Law law = Law::Eq13;               // the active law
  bool tracking_reference = false;   // MANEUVER tracks a resume reference or a minimum-time plan
  double reference_rad = 0.0;        // r(t) when tracking_reference, else the target
  // The estimator (all 0 / false while it is off or not started).
  bool estimator_running = false;    // estimator.enabled and started
  bool estimating = false;           // FDI Estimate: the law acts on the (updated) estimate
  bool coasting = false;             // FDI Coast: sensor isolated, flying on the prediction
  double theta_hat_rad = 0.0;        // theta2 estimate (bias removed)
  double rate_hat_rad_s = 0.0;
  double sigma_theta_rad = 0.0;      // its 1-sigma
  double bias_hat_rad = 0.0;         // angle sensor bias estimate
  double res_i_hat_ohm = 0.0;        // Res_i estimate
  double torque_scale_hat = 0.0;     // k_ed estimate (1 when estimator.torque_scale = 0)
  SensorHealth sensor_health = SensorHealth::Trusted;
};

struct ControllerCounters {
  uint64_t cycles = 0;
  uint64_t samples_used = 0;
  uint64_t samples_rejected = 0;      // failed invalid/time/jump checks
  uint64_t e2e_rejected_frames = 0;
  uint64_t e2e_sequence_frames = 0;
  uint64_t saturated_cycles = 0;
  double saturated_s = 0.0;           // simulation time in MANEUVER with the law clamped
  double safe_s = 0.0;
  uint64_t safe_entries = 0;          // auto SAFE entries
  uint64_t recoveries = 0;            // auto SAFE exits
  uint64_t guard_trips = 0;
  uint64_t actuator_reports = 0;          // plant telemetry reports checked
  uint64_t actuator_mismatches = 0;       // reports that disagreed with the commands
  uint64_t foreign_frames = 0;
  uint64_t stalls = 0;
  uint64_t requests_accepted = 0;
  uint64_t requests_rejected = 0;
  uint64_t law_requests_refused = 0;    // law changes alone during a maneuver (RequestResult::LawInManeuver)
  uint64_t resume_plans = 0;            // MANEUVER entries with a re-planned reference
  uint64_t resume_deferred_cycles = 0;  // cycles MANEUVER was not entered: the gate refused
  uint64_t maneuver_entries = 0;        // entries into MANEUVER (each through the gate)
  uint64_t safe_damping_cycles = 0;     // SAFE cycles that commanded the damping law
  uint64_t time_jumps_ahead = 0;        // samples whose time was ahead by more than time_jump_cycles
  uint64_t time_rereferences = 0;       // clocks ahead confirmed and taken as the new reference
  uint64_t mintime_plans = 0;           // minimum-time plans computed (first plans and re-plans)
  uint64_t mintime_replans = 0;         // of which re-plans after a drift
  uint64_t mintime_plan_failures = 0;   // plans that did not exist (Eq. 13 used instead)
  uint64_t coast_cycles = 0;            // cycles with the sensor isolated, on the prediction
  double coast_s = 0.0;
  uint64_t fdi_safe_entries = 0;        // auto SAFE entries because coasting ran out
  uint64_t estimator_restarts = 0;      // last-resort restarts from the sample (see above)
  uint64_t estimator_long_gaps = 0;     // cycles whose prediction was cut to Estimator::kMaxPredictS
  uint64_t estimator_rewinds = 0;       // coasts that ran ahead of the plant, redone from the last reading
  uint64_t switch_times_known = 0;      // real time: intervals predicted with command_switch's instant
  std::array<uint64_t, kFaultBitCount> fault_events{};  // rising edges per FaultBit
  std::array<uint64_t, kFaultBitCount> fault_cycles{};  // cycles with the bit set
};

struct OperatorRequest {
  ModeRequest mode = ModeRequest::None;  // None: mode unchanged
  bool set_target = false;
  double target_rad = 0.0;
  bool set_gains = false;
  double wn_rad_s = 0.0;
  double zeta = 0.0;
  bool set_law = false;
  Law law = Law::Eq13;
};

// The law per maneuver (OperatorRequest::set_law; tether-cmd law, frame OperatorLaw): a law
// request is accepted in BOOT, STANDBY, HOLD and SAFE (it takes effect at the next entry into
// MANEUVER, which plans afresh), and in MANEUVER only together with a new target (the request
// is then a new maneuver: the law and the target change atomically, the minimum-time plan or
// Eq. 13 starts from the current state). A law change alone during a maneuver is refused
// (LawInManeuver, counted in requests_rejected and law_requests_refused): switching laws
// half-way would drop the plan being flown. Asking for the active law is always accepted.
enum class RequestResult : uint8_t { Accepted, Empty, BadMode, BadTarget, BadGains, LawInManeuver };
const char* to_string(RequestResult r);

// Target validation: theta must be finite, in (-pi, pi], with a feasible equilibrium
// resistance in [0, res_u_max] (inverse of Eq. 11) at which it is a STABLE equilibrium
// (d theta2ddot / d theta2 < 0 at rest). res_u_ohm is that resistance when ok.
struct TargetCheck {
  bool ok = false;
  double res_u_ohm = 0.0;
  const char* reason = "";
};
TargetCheck check_target(const Physics& ph, double target_rad);
// Gains validation: finite and inside the param_table ranges of controller.wn_rad_s/zeta.
bool check_gains(double wn_rad_s, double zeta);

// The output guard: true when u can go on the bus.
inline bool setpoint_in_range(const ResistorInput& u, double res_u_max_ohm) {
  return u.open_circuit || (u.res_u_ohm >= 0.0 && u.res_u_ohm <= res_u_max_ohm);  // NaN fails
}

class Controller {
 public:
  // p.controller gives the initial target, gains and the nominal period. The initial target
  // and gains must have passed check_target/check_gains (tether-fw validates its CLI); if not,
  // the controller still never emits an invalid setpoint: SAFE/HOLD fall back to res_u_max.
  // `safety` (the limits and timeouts of the checks above, in the units of the parameter
  // table) must pass validate() (common/config.hpp); the controller keeps a copy.
  Controller(const Physics& ph, const SafetyParams& safety);
  Controller(const Physics& ph, const SafetyParams& safety, ModeRequest initial_mode);
  // start_in_auto_safe (a restart during auto SAFE, firmware/state_file.hpp): starts in auto
  // SAFE returning to initial_mode (not Safe) after recover_cycles healthy samples, MANEUVER
  // through the gate.
  Controller(const Physics& ph, const SafetyParams& safety, ModeRequest initial_mode,
             bool start_in_auto_safe);

  // One control cycle, in four sections (the private members below, in this order):
  //   fault evaluation  the input's frames, the actuator report and the sample -> FaultBits,
  //                     whether the sample is used, the healthy streak;
  //   mode transition   BOOT/STANDBY/HOLD/MANEUVER/SAFE as described above;
  //   command           the setpoint of the (new) mode;
  //   guard and record  the output guard, the command history, counters, the output's fields.
  ControllerOutput step(const SensedInput& in, double dt_s);
  // Operator command (tether-cmd or the CLI's --mode). Validated; a rejected request changes
  // nothing. A mode request in BOOT or auto SAFE is remembered and applied when possible;
  // MANEUVER always by a later step(), through the gate.
  RequestResult request(const OperatorRequest& r);

  Mode mode() const { return mode_; }
  double target_rad() const { return target_rad_; }
  double target_res_u_ohm() const { return target_res_u_ohm_; }
  const ControlGains& gains() const { return gains_; }
  double wn_rad_s() const { return wn_rad_s_; }
  double zeta() const { return zeta_; }
  Law law() const { return law_; }
  const MinTimeTracker& mintime() const { return tracker_; }
  const ControllerCounters& counters() const { return c_; }
  // The estimator (nullptr while estimator.enabled = 0 or before its first sample) and the FDI.
  const Estimator* estimator() const { return est_ ? &*est_ : nullptr; }
  const FaultMonitor& fdi() const { return fdi_; }
  bool estimator_enabled() const { return est_enabled_; }
  // The FDI's coast bound of this cycle ("Coast bound per law" above): fdi_coast_sigma_theta_rad,
  // times A(wn) / A(track_wn) while the minimum-time tracker flies a plan in MANEUVER.
  double coast_bound_rad() const;
  const Physics& physics() const { return ph_; }
  const SafetyParams& limits() const { return lim_; }
  bool manual_safe() const { return manual_safe_; }
  bool auto_safe() const { return mode_ == Mode::Safe && !manual_safe_; }
  // The mode the operator asked for: Safe when in manual SAFE; in auto SAFE the mode it will
  // return to; in BOOT the pending request (Standby if none); in STANDBY/HOLD a request not yet
  // applied (a MANEUVER the gate defers).
  ModeRequest operator_mode() const;

 private:
  // What fault evaluation hands to the later sections of step().
  struct CycleHealth {
    uint16_t faults = 0;  // FaultBits of this cycle (the guard may add kFaultGuard)
    bool used = false;    // this cycle's sample passed the checks
    bool checks_passed = false;  // the threshold checks passed (with the estimator: `used`
                                 // is whether the FDI used the sample)
    FdiDecision fdi = FdiDecision::Estimate;  // the FDI's decision (estimator running)
    bool plant_restarted = false;
  };
  CycleHealth evaluate_faults(const SensedInput& in);
  uint16_t frame_faults(const SensedInput& in);      // frames and node reports
  uint16_t actuator_faults(const SensedInput& in);   // the actuator report vs the commands
  uint16_t sample_faults(const SensedInput& in, bool& used);  // the sample, staleness
  void transition(const CycleHealth& h);
  void recover_from_safe();
  ControllerOutput command_for_mode(const CycleHealth& h, double dt_s);
  void safe_command(const CycleHealth& h, ControllerOutput& out);
  void maneuver_command(double dt_s, ControllerOutput& out);
  void plan_if_pending();
  void guard(ControllerOutput& out, CycleHealth& h);
  void record(ControllerOutput& out, const CycleHealth& h, Mode mode_at_start, double dt_s);

  uint16_t check_sample(const SensedInput& in);
  bool actuator_disagrees(const SensedInput& in) const;
  ResistorInput safe_damping_command(const ResistorInput& hold) const;
  void enter(Mode m);
  // The one way into MANEUVER: enters it (re-planned reference) when resume_allowed(); true
  // when in MANEUVER afterwards.
  bool enter_maneuver_through_gate();
  bool resume_allowed() const;  // the MANEUVER gate passes from good_x_
  // The resume set widened to x (see the gate above).
  double resume_lo_for(const TetherState& x) const;
  double resume_hi_for(const TetherState& x) const;
  ResistorInput hold_command() const;

  // The estimator block (see the header's "The estimator"): runs the filter and the FDI on this
  // cycle's input, replaces good_x_ by the estimate; serious_faults() is the mask that sends to
  // SAFE (kSafeFaults without the estimator). Called by step() only when est_enabled_ (the one
  // guard); estimator_record only when estimator_active().
  void estimator_cycle(const SensedInput& in, double dt_s, CycleHealth& h);
  bool estimator_active() const { return est_enabled_ && est_.has_value(); }
  bool safe_fault(const CycleHealth& h) const;
  // The law's amplification A(wn) = max(1, |d theta2ddot / d theta2| / wn^2) at the target;
  // A(wn) and A(track_wn) are computed when the target or the gains change (construction and
  // request()), not per cycle.
  double law_amplification(double wn_rad_s) const;
  void update_law_amplifications();
  double amp_law_ = 1.0, amp_track_ = 1.0;
  void estimator_record(ControllerOutput& out, const CycleHealth& h, double dt_s);
  bool est_enabled_ = false;
  std::optional<Estimator> est_;
  // The filter as it was after the last reading (rewind; its changing part only: a whole
  // Estimator copy per reading cost about 3 % of an offline run).
  std::optional<Estimator::Snapshot> est_snap_;
  ResistorInput snap_input_end_{};   // est_input_end_ as it was then
  bool snap_have_input_end_ = false;
  // The coast's last kCoastPoints cycles, each as the filter stood after it (see "Rewind").
  struct CoastPoint {
    double coasted_s = 0.0;  // the filter's time past est_sample_time_s_
    Estimator::Snapshot snap;
    ResistorInput input_end{};
    bool have_input_end = false;
  };
  static constexpr size_t kCoastPoints = 64;
  std::array<CoastPoint, kCoastPoints> coast_points_{};
  size_t coast_points_n_ = 0, coast_points_next_ = 0;
  void rewind_coast(double elapsed_s);
  uint32_t lr_streak_ = 0;  // consecutive checked readings within jump_tol_rad of the prediction
  FaultMonitor fdi_;
  FdiOutput last_fdi_{};
  double est_sample_time_s_ = 0.0;   // last sample time the filter was advanced to
  double est_coasted_s_ = 0.0;       // predicted since that sample without one
  uint32_t consistent_checks_ = 0;   // consecutive samples that passed the threshold checks
  ResistorInput reported_{};         // the plant's last actuator report (applied resistance)
  bool have_reported_ = false;
  // Real time: the actuator reports by sample (see "predict" above).
  struct ActuatorReport {
    bool valid = false;
    uint8_t sample = 0;
    double ctrl_time_s = 0.0;  // the controller's clock when it arrived
    ResistorInput applied{};
  };
  static constexpr size_t kActuatorReports = 4;
  std::array<ActuatorReport, kActuatorReports> reports_{};
  size_t reports_next_ = 0;
  bool est_at_sample_ = false;       // the filter's time is its last sample's (no coast since)
  uint8_t est_sample_counter_ = 0;   // that sample's counter mod 256
  ResistorInput est_input_end_{};    // the input the last predicted interval ended with
  bool have_est_input_end_ = false;
  const ActuatorReport* report_for(uint8_t sample) const;
  bool actuator_doubt_ = false;      // the actuator disagreed since the sensor was last trusted
  bool doubt_reacquired_ = false;    // ... and the prediction was widened for it

  Physics ph_;
  SafetyParams lim_;
  double resume_lo_rad_;  // the resume set, lim_.resume_theta_{min,max}_deg in rad
  double resume_hi_rad_;
  double period_s_;
  // Thresholds of the per-cycle checks: products of parameters that never change after the
  // constructor (lim_, period_s_, ph_), formed there once, each as the checks wrote it.
  // The time-jump window (kFaultTime, a sample time ahead): time_jump_cycles periods plus
  // 1e-9 of a period for rounding. The plausibility test (sample_time_plausible) adds the two
  // parts one after the other to the elapsed time, the ahead tests add their sum: two
  // roundings, kept as the checks were written (results bit for bit).
  double jump_window_s_ = 0.0;           // lim_.time_jump_cycles * period_s_
  double jump_window_eps_s_ = 0.0;       // 1e-9 * period_s_
  double jump_window_with_eps_s_ = 0.0;  // jump_window_s_ + jump_window_eps_s_
  double jump_check_max_s_ = 0.0;    // lim_.jump_check_max_cycles * period_s_
  double stale_after_s_ = 0.0;       // (lim_.stale_cycles - 1e-9) * period_s_
  double actuator_slack_ohm_ = 0.0;  // slew * period_s_ + quantization / 2
  double blind_after_s_ = 0.0;       // (controller.track_blind_cycles - 1e-9) * period_s_
  double res_max_ohm_;
  double target_rad_;
  double target_res_u_ohm_;
  double wn_rad_s_;
  double zeta_;
  ControlGains gains_;
  Law law_ = Law::Eq13;
  MinTimeConfig mt_cfg_{};
  MinTimeTracker tracker_{};
  bool mt_plan_pending_ = true;
  double mt_retry_after_s_ = 0.0;  // sample time before which a failed first plan is not retried
  void mintime_command(double dt_s, ControllerOutput& out);
  bool mintime_blind() const;       // blind hold (see "Blind hold" above)
  bool mt_have_report_ = false;     // an actuator report has arrived ...
  double mt_report_s_ = 0.0;        // ... last at this controller time
  bool mt_was_blind_ = false;
  bool have_plant_time_ = false;  // this cycle's SensedInput::plant_time_s
  double plant_time_s_ = 0.0;

  Mode mode_ = Mode::Boot;
  Mode resume_mode_ = Mode::Standby;  // where auto SAFE returns to
  ModeRequest pending_ = ModeRequest::None;
  bool manual_safe_ = false;

  double t_s_ = 0.0;
  bool have_ref_ = false;
  double ref_time_s_ = 0.0;       // last plausible sample
  double ref_ctrl_time_s_ = 0.0;  // controller time when it arrived
  TetherState ref_x_{};
  // A clock ahead of the reference, not yet confirmed: its newest sample and how many
  // consecutive samples agreed with it.
  uint32_t ahead_n_ = 0;
  double ahead_time_s_ = 0.0;
  double ahead_ctrl_time_s_ = 0.0;
  bool have_good_ = false;
  double good_ctrl_time_s_ = 0.0;  // controller time of the last healthy sample
  double good_sample_time_s_ = 0.0;
  TetherState good_x_{};
  uint32_t healthy_streak_ = 0;
  bool sample_time_plausible_ = false;
  uint16_t prev_faults_ = 0;
  static constexpr size_t kRecentCommands = 3;
  // A command is the one an actuator report shows when they agree within the report's LSB
  // (PlantActuator.res_applied_ohm, 0.01 Ohm: can/codec/catalogue.hpp; the setpoint's is 0.001).
  static constexpr double kReportMatchOhm = 0.01;
  std::array<ResistorInput, kRecentCommands> recent_cmd_{};  // commands sent, newest first
  // The plant time each of them left at (SensedInput::plant_time_s; NaN when not known).
  std::array<double, kRecentCommands> recent_sent_s_{};
  size_t recent_count_ = 0;
  uint32_t actuator_bad_streak_ = 0;
  bool plan_pending_ = false;  // plan a resume reference in the next MANEUVER output
  bool have_plan_ = false;
  ResumePlan plan_{};
  double plan_t0_s_ = 0.0;
  ControllerCounters c_{};
};

}  // namespace tether::fw
