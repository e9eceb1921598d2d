// The estimator's real-time start-up, in-process (no sockets): the plant of the real-time rig
// applies each command when the bus delivers it, not at the sample the command answers. Here the
// truth (the model's physics, RK4 at the plant's step) applies a command cmd_delay_periods after
// its sample, the first setpoints of the run may never reach it (it keeps its initial, equilibrium
// resistance until then, as the rig's plant does until the first setpoint arrives), and the
// plant's actuator report of sample k (the resistance applied at that instant, tied to the sample
// by its counter) may arrive one cycle late. The Fig. 6 maneuver at the campaign's 10 s cycles.
// With SensedInput::command_timing_unknown (what tether-fw sets in real time) the filter
// predicts each interval with the reported resistances (Estimator::predict_switch) and never
// isolates the healthy sensor; with the lockstep prediction (the last command) the same runs
// gate healthy samples and go to SAFE (the rig's real-time integration tests saw exactly this).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <deque>
#include <utility>

#include "common/equilibria.hpp"
#include "firmware/controller.hpp"
#include "tests/firmware/sensed_input.hpp"

namespace tether::fw {
namespace {

struct RtTiming {
  double cmd_delay_periods = 0.0;  // a command reaches the plant this long after its sample
  int lost_first_setpoints = 0;    // the first setpoints never reach the plant
  bool report_late = false;        // the report of sample k arrives with sample k + 1
  bool timing_unknown = true;      // SensedInput::command_timing_unknown
  // The rig's plant instead (grid = true): the command leaves phase * dt after its sample (the
  // controller's loop runs at that phase of the plant's), arrives arrival_s later and acts from
  // the start of the plant step (plant.step_s, from every sample instant) in which it arrived
  // (plant/plant_node.hpp, "Arrival times"); cmd_delay_periods is then unused.
  bool grid = false;
  double phase = 0.0;
  double arrival_s = 0.0;
  bool plant_time = false;  // SensedInput::plant_time_s = the departure, margin margin_s
  double margin_s = 0.0;
};

struct RtRun {
  ControllerCounters counters{};
  FdiCounters fdi{};
  Mode last_mode = Mode::Boot;
  uint64_t safe_cycles = 0;
  uint64_t switch_predicts = 0;
  double final_theta_rad = 0.0;
  double max_dev_rad = 0.0;  // from the reference run's path (when given)
  double final_res_i_ohm = 0.0;  // the estimate at the end (0 without the estimator)
  uint64_t switch_times_known = 0;
  std::vector<double> theta_rad;
};

constexpr double kFromDeg = -82.82;
constexpr double kToDeg = -14.08;

Params fig6() {
  Params p;
  p.controller.target_deg = kToDeg;
  p.controller.wn_rad_s = 1.7e-4;
  p.controller.zeta = 1.0;
  p.controller.period_s = 10.0;
  p.estimator.enabled = 1;
  return p;
}

RtRun fly(const Params& p, const RtTiming& tm, double duration_s, const RtRun* reference = nullptr) {
  const Physics ph(p);
  Controller ctl(model_physics(p), SafetyParams{}, ModeRequest::Maneuver);
  const double dt = p.controller.period_s;
  const double h_plant = p.plant.step_s;
  TetherState x{deg_to_rad(kFromDeg), 0.0};
  ResistorInput u{false, equilibrium_resistance(ph, x.theta_rad).res_u_ohm};
  ResistorInput u_prev_sample = u;  // applied at the previous sample (the late report)
  std::deque<std::pair<double, ResistorInput>> pending;  // (apply time, command), in order
  int sent = 0;
  RtRun r;
  const auto n = static_cast<long>(std::llround(duration_s / dt));
  for (long k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) * dt;
    SensedInput in = testing::sample_at(static_cast<uint32_t>(k), t, x);
    in.command_timing_unknown = tm.timing_unknown;
    if (tm.plant_time) {
      in.has_plant_time = true;
      in.plant_time_s = t + tm.phase * dt;
      in.plant_time_margin_s = tm.margin_s;
    }
    const ResistorInput reported = tm.report_late ? u_prev_sample : u;
    if (!tm.report_late || k > 0) {
      testing::report_applied(in, reported);
      in.actuator_sample_counter = static_cast<uint8_t>((tm.report_late ? k - 1 : k) & 0xFF);
    }
    u_prev_sample = u;
    const ControllerOutput o = ctl.step(in, k == 0 ? 0.0 : dt);
    r.theta_rad.push_back(x.theta_rad);
    if (reference && static_cast<size_t>(k) < reference->theta_rad.size()) {
      r.max_dev_rad = std::fmax(r.max_dev_rad, std::fabs(wrap_angle_rad(x.theta_rad - reference->theta_rad[k])));
    }
    if (o.mode == Mode::Safe) ++r.safe_cycles;
    r.last_mode = o.mode;
    if (o.setpoint_valid && ++sent > tm.lost_first_setpoints) {
      double at = t + tm.cmd_delay_periods * dt;
      if (tm.grid) {  // the start of the plant step the arrival falls in (sample instants k dt)
        const double arrival = t + tm.phase * dt + tm.arrival_s;
        const double k0 = std::floor(arrival / dt + 1e-9) * dt;
        at = k0 + std::floor((arrival - k0) / h_plant + 1e-9) * h_plant;
      }
      pending.emplace_back(at, o.command);
    }
    // The truth over [t, t + dt]: RK4 at the plant's step, each command from its instant on.
    double tt = t;
    const double t_end = t + dt;
    while (tt < t_end - 1e-9) {
      while (!pending.empty() && pending.front().first <= tt + 1e-9) {
        u = pending.front().second;
        pending.pop_front();
      }
      double next = std::min(t_end, (std::floor(tt / h_plant + 1e-9) + 1.0) * h_plant);
      if (!pending.empty()) next = std::min(next, pending.front().first);
      x = rk4_step(ph, tt, x, u, next - tt);
      tt = next;
    }
    // A command due at t_end acts from there; the rig's plant (grid) reports at sample k + 1
    // what it applied up to it (a command arriving after that sample went out is in the next
    // report), the delayed-command model the value in effect at t_end.
    while (!tm.grid && !pending.empty() && pending.front().first <= t_end + 1e-9) {
      u = pending.front().second;
      pending.pop_front();
    }
  }
  r.counters = ctl.counters();
  r.fdi = ctl.fdi().counters();
  if (ctl.estimator()) {
    r.switch_predicts = ctl.estimator()->counters().switch_predicts;
    r.final_res_i_ohm = ctl.estimator()->res_i_ohm();
  }
  r.switch_times_known = r.counters.switch_times_known;
  r.final_theta_rad = x.theta_rad;
  return r;
}

void print(const char* what, const RtTiming& tm, const RtRun& r) {
  std::printf("%s: delay %.1f periods, first %d setpoints lost%s, %s prediction: isolations %llu, "
              "SAFE cycles %llu, coasted %.0f s, switch predicts %llu, final %.3f deg, max dev %.4f deg\n",
              what, tm.cmd_delay_periods, tm.lost_first_setpoints, tm.report_late ? ", report a cycle late" : "",
              tm.timing_unknown ? "reported-switch" : "last-command",
              static_cast<unsigned long long>(r.fdi.isolations),
              static_cast<unsigned long long>(r.safe_cycles), r.counters.coast_s,
              static_cast<unsigned long long>(r.switch_predicts), rad_to_deg(r.final_theta_rad),
              rad_to_deg(r.max_dev_rad));
}

// Some of these make the plant's actuator report disagree with the last commands for two
// cycles (the first setpoints lost, a report a cycle late): the controller's actuator check
// then sends to SAFE for a few cycles on any path (kFaultActuator), the raw-sample one too.
const RtTiming kLateTimings[] = {
    {0.3, 0, false, true},   // the command a third of a period late
    {1.0, 0, false, true},   // a full period late: applied at the next sample
    {1.1, 0, true, true},    // after the next sample, and the report a cycle late
    {0.5, 1, true, true},    // the first setpoint never arrives, the report a cycle late
    {0.8, 2, false, true},   // the first two setpoints never arrive
    {0.95, 1, true, true},   // all of it
    {1.3, 1, false, true},
};

TEST(ControllerEstimatorRealTimeStartUp, LateCommandsAndALateFirstSetpointDoNotIsolateTheHealthySensor) {
  for (const RtTiming& tm : kLateTimings) {
    Params raw_p = fig6();
    raw_p.estimator.enabled = 0;
    const RtRun raw = fly(raw_p, tm, 60000.0);
    print("raw sample", tm, raw);
    const RtRun r = fly(fig6(), tm, 60000.0, &raw);
    print("estimator", tm, r);
    EXPECT_EQ(r.fdi.isolations, 0u) << "a healthy sensor is never isolated";
    EXPECT_EQ(r.counters.coast_cycles, 0u);
    EXPECT_EQ(r.counters.estimator_restarts, 0u);
    EXPECT_EQ(r.counters.fdi_safe_entries, 0u);
    EXPECT_EQ(r.safe_cycles, raw.safe_cycles) << "SAFE only as long as the actuator check asks";
    EXPECT_EQ(r.last_mode, Mode::Maneuver);
    EXPECT_GT(r.switch_predicts, 0u) << "the reported switches were predicted";
    // At 60000 s the lockstep run is 0.06 deg from the target, the raw-sample controller with
    // these timings 0.09-0.18 deg: late commands slow the settling on any path.
    EXPECT_LT(std::fabs(rad_to_deg(r.final_theta_rad) - kToDeg), 0.35) << "the maneuver settles";
    EXPECT_LT(rad_to_deg(r.max_dev_rad), 1.0) << "near the raw-sample controller's path";
  }
}

TEST(ControllerEstimatorRealTimeStartUp, TheLockstepPredictionWithTheseTimingsGatesHealthySamples) {
  // What the fix is for: the same runs predicted with the last command (the lockstep rule)
  // isolate the healthy sensor and stay in SAFE far longer than the actuator check asks.
  uint64_t failed_runs = 0;
  for (RtTiming tm : kLateTimings) {
    Params raw_p = fig6();
    raw_p.estimator.enabled = 0;
    const RtRun raw = fly(raw_p, tm, 60000.0);
    tm.timing_unknown = false;
    const RtRun r = fly(fig6(), tm, 60000.0);
    print("estimator", tm, r);
    EXPECT_EQ(r.switch_predicts, 0u);
    if (r.counters.coast_cycles > 0 || r.safe_cycles > raw.safe_cycles) ++failed_runs;
  }
  EXPECT_GE(failed_runs, 4u) << "the late timings must reproduce the real-time start-up failure";
}

// The rig's real-time plant: a command acts from the start of the plant step in which it
// arrived, at a fixed phase of the loops (the campaign's realtime baseline: 10 s cycles, 10 s
// plant steps, so from the sample instant it answers). Predicting the switch at mid-interval
// (no plant time) leaks the timing error into the Res_i and bias estimates and Eq. 13 on the
// estimated Res_i leaves a steady offset (the rig's realtime baseline ended 0.083 deg off, Res_i
// 43.653 Ohm against 43.608); with the departure's plant time the controller predicts the
// switch at the plant's step (command_switch) and ends as close as lockstep does.
TEST(ControllerEstimatorRealTimeStartUp, TheSwitchAtThePlantsStepKeepsResIAndTheFinalAngleTrue) {
  const double res_i_truth = model_physics(fig6()).derived().res_i_ohm;
  struct Case {
    double step_s, phase, arrival_s, margin_s;
    bool unambiguous;  // no step boundary within [departure, departure + margin]
  };
  // 0.9 s: tether-fw's margin at x1800 (kCommandArrivalMarginNs); 0: the arrival known exactly.
  // The third: the loops in the phase where every command leaves 0.1 s before the next sample
  // and arrives 0.1 s after it (the campaign's baseline saw sample ages of 9.86 s p50, 10.1 s
  // max): each acts from the next step, the report at the next sample still shows the one
  // before, whose departure lies before the interval (left before t0: the whole interval).
  // The next two are hil.sh's timing (10 s cycles, 1 s plant steps, x1800): the command leaves
  // 4.5 s after its sample and arrives 0.05 s later, in the 4..5 s step, while 0.9 s of margin
  // also allows the next one. The last: 1 s steps in the late phase (the integration tests'
  // timing, realtime_x720 once): each command acts from the sample after the next one, and the
  // law's first commands from rest differ by less than the report's LSB, so the report matches
  // the newer one, sent 9.9 s into the interval, while the older one acted from its start.
  for (const Case c : {Case{10.0, 0.3, 0.05, 0.9, true}, Case{10.0, 0.7, 0.05, 0.9, true},
                       Case{10.0, 0.99, 0.2, 0.9, true}, Case{1.0, 0.45, 0.05, 0.0, true},
                       Case{1.0, 0.45, 0.05, 0.9, false}, Case{1.0, 0.99, 0.2, 0.9, true}}) {
    Params p = fig6();
    p.sensor.period_s = p.controller.period_s;  // the campaign's: a sample every cycle
    p.plant.step_s = c.step_s;
    RtTiming known{};
    known.grid = true;
    known.phase = c.phase;
    known.arrival_s = c.arrival_s;
    known.plant_time = true;
    known.margin_s = c.margin_s;
    RtTiming mid = known;
    mid.plant_time = false;  // the mid-interval model
    const RtRun rk = fly(p, known, 80000.0);
    const RtRun rm = fly(p, mid, 80000.0);
    const double err_k = std::fabs(rad_to_deg(rk.final_theta_rad) - kToDeg);
    const double err_m = std::fabs(rad_to_deg(rm.final_theta_rad) - kToDeg);
    const double res_k = std::fabs(rk.final_res_i_ohm - res_i_truth), res_m = std::fabs(rm.final_res_i_ohm - res_i_truth);
    std::printf("plant step %.0f s, phase %.2f, margin %.1f s: switch at the plant's step: final error %.4f deg, "
                "Res_i %.4f Ohm (%llu intervals); mid-interval: %.4f deg, Res_i %.4f Ohm; truth Res_i %.4f Ohm\n",
                c.step_s, c.phase, c.margin_s, err_k, rk.final_res_i_ohm,
                static_cast<unsigned long long>(rk.switch_times_known), err_m, rm.final_res_i_ohm, res_i_truth);
    EXPECT_GT(rk.switch_times_known, 7900u) << "every interval but the first has a known switch";
    EXPECT_EQ(rm.switch_times_known, 0u);
    EXPECT_EQ(rk.fdi.isolations, 0u);
    EXPECT_EQ(rk.last_mode, Mode::Maneuver);
    EXPECT_GT(res_m, 0.004) << "the mid-interval model's bias, which the known switch removes";
    if (c.unambiguous) {
      // 2e-4: the newest of two commands within the report's LSB taken as the switch instead of
      // the older one (the late phase at 1 s steps) left 9e-4.
      EXPECT_LT(res_k, 2e-4) << "Res_i estimated without the timing's bias";
    } else {
      EXPECT_LT(res_k, 0.5 * res_m) << "an uncertain switch between two steps: still better";
    }
    EXPECT_LT(err_k, err_m);
    // 10 s steps: the command acts from the sample it answers, as in lockstep (0.0046 deg at
    // 80000 s); in the late phase from the next sample (the loop's delay: 0.018 deg).
    if (c.step_s == 10.0 && c.phase * p.controller.period_s + c.arrival_s < c.step_s) {
      EXPECT_LT(err_k, 0.006) << "as close as lockstep";
    }
  }
}

// Rewind (firmware/controller.hpp "Rewind"): Fig. 6 at 10 s cycles, a sample every cycle to
// 2000 s, then `gap` cycles without one, of which only the first 8 advance the plant (its clock
// then stands still: the next reading is the sample of 2080 s). With a 10-cycle gap the coast
// ran 20 s past that reading; it must go back to its own point at 2080 s, so the filter ends
// bit for bit where the 8-cycle gap (no rewind) leaves it. (Going back to the last reading
// instead re-predicted the 80 s on one command: the real-time delay-sensor-20ms row.)
struct GapRun {
  EstimatorState x{};
  double sigma_theta_rad = 0.0, time_s = 0.0;
  uint64_t rewinds = 0;
};
GapRun fly_gap(int gap) {
  const Params p = fig6();
  const Physics ph(p);
  Controller ctl(model_physics(p), SafetyParams{}, ModeRequest::Maneuver);
  const double dt = p.controller.period_s;
  TetherState x{deg_to_rad(kFromDeg), 0.0};
  ResistorInput u{false, equilibrium_resistance(ph, x.theta_rad).res_u_ohm};
  uint32_t k = 0;
  double t = 0.0;
  const auto advance = [&](const ControllerOutput& o) {
    if (o.setpoint_valid) u = o.command;  // lockstep: from the sample's instant on
    x = rk4_step(ph, t, x, u, dt);
    t += dt;
    ++k;
  };
  while (t < 2000.0 - 1e-9) {
    SensedInput in = testing::sample_at(k, t, x);
    testing::report_applied(in, u);
    advance(ctl.step(in, k == 0 ? 0.0 : dt));
  }
  SensedInput last = testing::sample_at(k, t, x);
  testing::report_applied(last, u);
  advance(ctl.step(last, dt));  // the sample of 2000 s
  for (int j = 1; j <= gap; ++j) {
    const ControllerOutput o = ctl.step(testing::sample_at(k, t, x, false), dt);
    if (j < 8) advance(o);
  }
  SensedInput late = testing::sample_at(k, t, x);  // 2080 s
  testing::report_applied(late, u);
  ctl.step(late, dt);
  GapRun r;
  r.x = ctl.estimator()->state();
  r.sigma_theta_rad = ctl.estimator()->sigma_theta_rad();
  r.time_s = ctl.estimator()->time_s();
  r.rewinds = ctl.counters().estimator_rewinds;
  return r;
}

TEST(ControllerEstimatorRewind, ACoastAheadOfALateReadingGoesBackToItsNewestPointNotPastIt) {
  const GapRun ref = fly_gap(8);
  const GapRun ahead = fly_gap(10);
  EXPECT_EQ(ref.rewinds, 0u);
  EXPECT_EQ(ahead.rewinds, 1u);
  EXPECT_DOUBLE_EQ(ref.time_s, 2080.0);
  EXPECT_EQ(ahead.time_s, ref.time_s);
  EXPECT_EQ(ahead.x.theta_rad, ref.x.theta_rad);
  EXPECT_EQ(ahead.x.rate_rad_s, ref.x.rate_rad_s);
  EXPECT_EQ(ahead.x.bias_rad, ref.x.bias_rad);
  EXPECT_EQ(ahead.x.res_i_ohm, ref.x.res_i_ohm);
  EXPECT_EQ(ahead.sigma_theta_rad, ref.sigma_theta_rad);
}

TEST(ControllerEstimatorRealTimeStartUp, InLockstepTheRealTimeRuleIsNotUsed) {
  // Lockstep timing (commands from their sample on, reports with their sample): the flag off
  // predicts with the last command, as before; no interval is predicted as a switch.
  const Params p = fig6();
  const RtRun r = fly(p, RtTiming{0.0, 0, false, false}, 20000.0);
  EXPECT_EQ(r.switch_predicts, 0u);
  EXPECT_EQ(r.fdi.isolations, 0u);
  EXPECT_EQ(r.counters.coast_cycles, 0u);
}

}  // namespace
}  // namespace tether::fw
