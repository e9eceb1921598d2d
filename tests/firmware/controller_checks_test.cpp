// The controller's actuator, frozen-sensor, foreign-frame and stall checks (kFaultActuator,
// kFaultFrozen, kFaultForeign, kFaultStall), the SAFE damping law and the resume rate gate.
#include <gtest/gtest.h>

#include <cmath>

#include "common/config.hpp"
#include "common/equilibria.hpp"
#include "common/physics.hpp"
#include "firmware/controller.hpp"

namespace tether::fw {
namespace {

// A controller in MANEUVER fed self-consistent samples of a tether moving at rate_rad_s, with
// plant telemetry that reports a chosen applied resistance.
Params ten_second_params() {
  Params p{};
  p.controller.period_s = 10.0;
  p.estimator.enabled = 0;  // the raw-sample path, whose threshold checks send to SAFE
  return p;
}

struct ChecksRig {
  Params p = ten_second_params();
  Physics ph{p};
  SafetyParams lim{};
  Controller ctl{ph, lim, ModeRequest::Maneuver};
  double dt = 10.0;
  double t = 0.0;
  uint32_t k = 0;
  TetherState x{deg_to_rad(-48.0), 6e-5};
  ResistorInput last_cmd{};

  SensedInput sample() {
    SensedInput in;
    in.has_sample = true;
    in.sample_counter = k;
    in.sample_time_s = t;
    in.x = x;
    return in;
  }
  ControllerOutput step(SensedInput in) {
    const ControllerOutput o = ctl.step(in, dt);
    if (o.setpoint_valid) last_cmd = o.command;
    ++k;
    t += dt;
    x.theta_rad += x.rate_rad_s * dt;
    return o;
  }
  // A sample plus the plant's report that it applies what was commanded last cycle.
  ControllerOutput step_following() {
    SensedInput in = sample();
    if (k > 0) report(in, last_cmd.open_circuit ? 0.0 : last_cmd.res_u_ohm, last_cmd.open_circuit);
    return step(in);
  }
  static void report(SensedInput& in, double applied_ohm, bool open, bool lost = false) {
    in.has_actuator = true;
    in.res_applied_ohm = applied_ohm;
    in.open_circuit = open;
    in.setpoint_lost = lost;
  }
  void to_maneuver() {
    for (int i = 0; i < 3; ++i) step_following();
    ASSERT_EQ(ctl.mode(), Mode::Maneuver);
  }
};

TEST(ActuatorCheck, AFollowingActuatorNeverRaisesTheFault) {
  ChecksRig r;
  r.to_maneuver();
  for (int i = 0; i < 200; ++i) {
    const ControllerOutput o = r.step_following();
    ASSERT_EQ(o.fault_flags, 0) << i;
    ASSERT_EQ(o.mode, Mode::Maneuver) << i;
  }
  EXPECT_GT(r.ctl.counters().actuator_reports, 190u);
  EXPECT_EQ(r.ctl.counters().actuator_mismatches, 0u);
}

TEST(ActuatorCheck, AReportLaggingByTwoCommandsStillAgrees) {
  ChecksRig r;
  r.to_maneuver();
  ResistorInput older[3]{r.last_cmd, r.last_cmd, r.last_cmd};
  for (int i = 0; i < 50; ++i) {
    SensedInput in = r.sample();
    ChecksRig::report(in, older[2].res_u_ohm, false);  // what was commanded three cycles before
    const ControllerOutput o = r.step(in);
    EXPECT_EQ(o.fault_flags & kFaultActuator, 0) << i;
    older[2] = older[1];
    older[1] = older[0];
    older[0] = o.command;
  }
}

TEST(ActuatorCheck, StuckResistorIsDetectedAfterMismatchCyclesAndHoldsSafeUntilItFollows) {
  ChecksRig r;
  r.to_maneuver();
  ControllerOutput o{};
  int cycles = 0;
  for (; cycles < 10 && o.mode != Mode::Safe; ++cycles) {
    SensedInput in = r.sample();
    ChecksRig::report(in, 400.0, false);  // stuck at 400 Ohm; the commands here are ~148 Ohm
    o = r.step(in);
  }
  EXPECT_EQ(cycles, static_cast<int>(r.lim.actuator_mismatch_cycles));
  EXPECT_NE(o.fault_flags & kFaultActuator, 0);
  for (int i = 0; i < 30; ++i) {  // still stuck: SAFE holds, whatever the healthy samples
    SensedInput in = r.sample();
    ChecksRig::report(in, 400.0, false);
    o = r.step(in);
    ASSERT_EQ(o.mode, Mode::Safe) << i;
    ASSERT_NE(o.fault_flags & kFaultActuator, 0) << i;
  }
  // The resistor follows again: healthy after one agreeing report, back after recover_cycles.
  int back = 0;
  for (; back < 100 && r.ctl.mode() == Mode::Safe; ++back) r.step_following();
  EXPECT_EQ(r.ctl.mode(), Mode::Maneuver);
  EXPECT_LE(back, static_cast<int>(r.lim.recover_cycles) + 2);
}

TEST(ActuatorCheck, OpenCircuitAndSetpointLossAreMismatches) {
  for (const bool open : {true, false}) {
    ChecksRig r;
    r.to_maneuver();
    ControllerOutput o{};
    for (uint32_t i = 0; i < r.lim.actuator_mismatch_cycles; ++i) {
      SensedInput in = r.sample();
      if (open) {
        ChecksRig::report(in, 0.0, true);
      } else {
        ChecksRig::report(in, r.last_cmd.res_u_ohm, false, /*lost=*/true);  // plant: no setpoint came
      }
      o = r.step(in);
    }
    EXPECT_NE(o.fault_flags & kFaultActuator, 0) << (open ? "open" : "setpoint lost");
    EXPECT_EQ(o.mode, Mode::Safe);
  }
}

TEST(ActuatorCheck, NoCheckBeforeTheFirstCommand) {
  ChecksRig r;
  SensedInput in = r.sample();
  ChecksRig::report(in, 0.0, true, true);  // plant's initial state: open, no setpoint yet
  EXPECT_EQ(r.step(in).fault_flags & kFaultActuator, 0);
  EXPECT_EQ(r.ctl.counters().actuator_reports, 0u);
}

TEST(FrozenSensor, AReadingThatDoesNotMoveWhileTheRateSaysItShouldIsAFault) {
  ChecksRig r;
  r.to_maneuver();
  const SensedInput held = r.sample();
  EXPECT_EQ(r.step(held).fault_flags, 0);
  SensedInput next = held;  // the same reading again at the next instant
  next.sample_time_s = held.sample_time_s + r.dt;
  const ControllerOutput f = r.step(next);
  EXPECT_EQ(f.fault_flags & kSafeFaults, kFaultFrozen) << "frozen, and nothing else";
  EXPECT_EQ(f.mode, Mode::Safe);
}

TEST(FrozenSensor, ATetherAtRestIsNotFrozen) {
  ChecksRig r;
  r.x = TetherState{deg_to_rad(-14.08), 0.0};
  r.ctl.request(OperatorRequest{ModeRequest::Hold, false, 0.0, false, 0.0, 0.0});
  for (int i = 0; i < 50; ++i) {
    const ControllerOutput o = r.step(r.sample());
    ASSERT_EQ(o.fault_flags & kFaultFrozen, 0) << i;
  }
}

TEST(FrozenSensor, SlowMotionBelowTheMinimumIsNotFlagged) {
  ChecksRig r;
  r.x.rate_rad_s = 0.5 * r.lim.frozen_min_motion_rad / r.dt;  // would move half the minimum
  r.to_maneuver();
  SensedInput in = r.sample();
  r.step(in);
  in.sample_time_s += r.dt;  // same angle, next instant
  EXPECT_EQ(r.step(in).fault_flags & kFaultFrozen, 0);
}

TEST(ForeignFrames, AreAdvisoryAndDoNotLeaveManeuver) {
  ChecksRig r;
  r.to_maneuver();
  SensedInput in = r.sample();
  ChecksRig::report(in, r.last_cmd.res_u_ohm, false);
  in.foreign_frames = 40;
  const ControllerOutput o = r.step(in);
  EXPECT_NE(o.fault_flags & kFaultForeign, 0);
  EXPECT_EQ(o.mode, Mode::Maneuver);
  EXPECT_EQ(r.ctl.counters().foreign_frames, 40u);
  EXPECT_EQ(r.step_following().fault_flags & kFaultForeign, 0) << "per cycle";
}

TEST(Stall, IsAdvisory) {
  ChecksRig r;
  r.to_maneuver();
  SensedInput in = r.sample();
  ChecksRig::report(in, r.last_cmd.res_u_ohm, false);
  in.stalled = true;
  const ControllerOutput o = r.step(in);
  EXPECT_EQ(o.fault_flags, kFaultStall);
  EXPECT_EQ(o.mode, Mode::Maneuver);
  EXPECT_EQ(r.ctl.counters().stalls, 1u);
}

TEST(SafeDamping, AtRestItIsExactlyTheTargetsEquilibriumResistance) {
  ChecksRig r;
  r.x = TetherState{deg_to_rad(-30.0), 0.0};
  r.ctl.request(OperatorRequest{ModeRequest::Safe, false, 0.0, false, 0.0, 0.0});
  const ControllerOutput o = r.step(r.sample());
  ASSERT_EQ(o.mode, Mode::Safe);
  EXPECT_FALSE(o.command.open_circuit);
  EXPECT_DOUBLE_EQ(o.command.res_u_ohm, r.ctl.target_res_u_ohm());
}

// Closed loop with the physics: a tether swinging fast in SAFE (after an open circuit, say)
// loses libration energy (relative to the target's equilibrium) much faster with the damping
// than with the constant Res_u*, and every command stays in the actuator range.
TEST(SafeDamping, BrakesASwingMuchFasterThanTheConstantResistance) {
  auto swing_energy_after = [](double damping_per_s, int steps, bool* in_range) {
    Params p{};
    const Physics ph(p);
    SafetyParams lim{};
    lim.safe_damping_per_s = damping_per_s;
    Controller ctl(ph, lim, ModeRequest::Safe);
    TetherState x{deg_to_rad(-9.0), -8e-4};  // the sensor-hold campaign state at the clear
    double t = 0.0;
    const double dt = 10.0;
    *in_range = true;
    for (int i = 0; i < steps; ++i) {
      SensedInput in;
      in.has_sample = true;
      in.sample_counter = static_cast<uint32_t>(i);
      in.sample_time_s = t;
      in.x = x;
      const ControllerOutput o = ctl.step(in, dt);
      if (!setpoint_in_range(o.command, p.actuator.res_u_max_ohm)) *in_range = false;
      for (int s = 0; s < 10; ++s) {  // RK4, 1 s substeps, command held
        const double h = 1.0;
        auto f = [&](const TetherState& y, double tt) { return ph.derivatives(tt, y, o.command); };
        const TetherState k1 = f(x, t);
        const TetherState k2 = f({x.theta_rad + h / 2 * k1.theta_rad, x.rate_rad_s + h / 2 * k1.rate_rad_s}, t + h / 2);
        const TetherState k3 = f({x.theta_rad + h / 2 * k2.theta_rad, x.rate_rad_s + h / 2 * k2.rate_rad_s}, t + h / 2);
        const TetherState k4 = f({x.theta_rad + h * k3.theta_rad, x.rate_rad_s + h * k3.rate_rad_s}, t + h);
        x.theta_rad += h / 6 * (k1.theta_rad + 2 * k2.theta_rad + 2 * k3.theta_rad + k4.theta_rad);
        x.rate_rad_s += h / 6 * (k1.rate_rad_s + 2 * k2.rate_rad_s + 2 * k3.rate_rad_s + k4.rate_rad_s);
        t += h;
      }
      x.theta_rad = wrap_angle_rad(x.theta_rad);
    }
    return std::fabs(x.rate_rad_s);
  };
  bool ok_damped = false, ok_plain = false;
  // 6000 s: the constant resistance leaves it swinging at ~1e-3 rad/s; the damping brakes it.
  const double damped = swing_energy_after(2e-3, 600, &ok_damped);
  const double plain = swing_energy_after(0.0, 600, &ok_plain);
  EXPECT_TRUE(ok_damped);
  EXPECT_TRUE(ok_plain);
  EXPECT_LT(damped, 0.3 * plain) << "damped " << damped << " plain " << plain;
  EXPECT_LT(damped, 3e-4) << "slow enough to resume";
}

TEST(ResumeGate, NoResumeWhileTheTetherMovesFasterThanTheLimit) {
  ChecksRig r;
  r.x = TetherState{deg_to_rad(-120.0), 2 * r.lim.resume_rate_max_rad_s};
  r.lim.safe_damping_per_s = 0.0;  // (the ChecksRig's controller was built with the defaults)
  // The initial MANEUVER is gated as well: too fast, the controller stays in STANDBY.
  for (int i = 0; i < 3; ++i) ASSERT_EQ(r.step_following().mode, Mode::Standby) << i;
  EXPECT_GT(r.ctl.counters().resume_deferred_cycles, 0u);
  SensedInput bad = r.sample();
  bad.plant_alive = false;
  ASSERT_EQ(r.step(bad).mode, Mode::Safe);
  for (int i = 0; i < 30; ++i) r.step(r.sample());  // inside the set, healthy, too fast
  EXPECT_LT(r.x.theta_rad, deg_to_rad(-5.0));
  EXPECT_EQ(r.ctl.mode(), Mode::Safe);
  EXPECT_GT(r.ctl.counters().resume_deferred_cycles, 0u);
}

}  // namespace
}  // namespace tether::fw

namespace tether::fw {
namespace {

TEST(SafetyParams, TheControllerChecksWithTheTableSectionAsGiven) {
  Params p;
  p.safety.stale_cycles = 7;
  p.safety.resume_theta_min_deg = -170.0;
  const Controller ctl(Physics(p), p.safety, ModeRequest::Maneuver);
  EXPECT_EQ(ctl.limits().stale_cycles, 7u);
  EXPECT_EQ(ctl.limits().recover_cycles, SafetyParams{}.recover_cycles);
  EXPECT_EQ(ctl.limits().resume_theta_min_deg, -170.0);
}

TEST(SafetyParams, AreSetThroughTheParameterTableAsIntegersWhereTheyCountCycles) {
  Params p;
  ConfigError err;
  ASSERT_TRUE(apply_set(p, "safety.stale_cycles=7", err)) << err.message;
  ASSERT_TRUE(apply_set(p, "safety.resume_rate_max_rad_s=1e-4", err)) << err.message;
  EXPECT_TRUE(validate(p, err)) << err.message;
  EXPECT_EQ(p.safety.stale_cycles, 7u);
  EXPECT_DOUBLE_EQ(p.safety.resume_rate_max_rad_s, 1e-4);
  EXPECT_FALSE(apply_set(p, "safety.stale_cycles=2.5", err));
  EXPECT_NE(err.message.find("safety.stale_cycles"), std::string::npos) << err.message;
  EXPECT_NE(err.message.find("integer"), std::string::npos) << err.message;
  EXPECT_EQ(p.safety.stale_cycles, 7u) << "a rejected value changes nothing";
  p.safety.stale_cycles = 0;  // built in code: out of the table's range [1, 1e5]
  EXPECT_FALSE(validate(p, err));
  EXPECT_NE(err.message.find("safety.stale_cycles"), std::string::npos) << err.message;
  p.safety.stale_cycles = 3;
  p.safety.resume_theta_min_deg = -90.0;
  p.safety.resume_theta_max_deg = -90.0;
  EXPECT_FALSE(validate(p, err)) << "an empty resume set";
}

}  // namespace
}  // namespace tether::fw
