// Mode logic of the pure controller: every transition, every fault trigger with its detection
// latency in cycles, recovery, operator request validation, and the no-heap contract of step().
// Most tests run the raw-sample path (estimator.enabled = 0, set explicitly): the threshold
// checks and their SAFE logic, which are also what the estimator path reports. The tests at the
// end (EstRig) run the default, the estimator on: the same sensor faults are flagged in the same
// cycle but ridden through on the estimate (coast), SAFE only when sigma(theta2) passes the
// bound, recovery after the documented sample counts, and the estimate never jumps.
#include <gtest/gtest.h>

#include <atomic>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <new>

#include "common/equilibria.hpp"
#include "common/physics.hpp"
#include "firmware/controller.hpp"

// Counts global allocations so that the test can prove step() does not allocate. (GCC 12 flags
// free() inside a replaced operator delete as mismatched wherever it inlines both: false alarm.)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
namespace {
std::atomic<uint64_t> g_allocs{0};
}
void* operator new(std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace tether::fw {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kFrom = deg_to_rad(-82.82);

// The raw-sample controller: estimator.enabled = 0 (the default is 1), so that a sensor fault
// sends to SAFE by the threshold checks (the logic these tests pin down).
Params default_params() {
  Params p;
  p.estimator.enabled = 0;
  return p;
}

// Drives a raw-sample controller with a steady, plausible sensor stream (rest at kFrom) and lets
// each test corrupt single cycles.
struct Rig {
  Physics ph{default_params()};
  SafetyParams lim{};
  Controller ctl;
  uint32_t k = 0;  // next sample index
  double dt = 1.0;
  double theta = kFrom;  // what healthy samples read

  explicit Rig(ModeRequest initial = ModeRequest::Maneuver) : ctl(ph, lim, initial) {}

  SensedInput healthy() {
    SensedInput in;
    in.has_sample = true;
    in.sample_counter = k;
    in.sample_time_s = k * dt;
    in.x = TetherState{theta, 0.0};
    return in;
  }
  ControllerOutput step(SensedInput in) {
    ++k;
    return ctl.step(in, dt);
  }
  ControllerOutput step_healthy() { return step(healthy()); }
  ControllerOutput step_empty() {
    ++k;
    SensedInput in;
    return ctl.step(in, dt);
  }
  // BOOT -> STANDBY -> MANEUVER on two healthy samples.
  void to_maneuver() {
    ASSERT_EQ(step_healthy().mode, Mode::Standby);
    ASSERT_EQ(step_healthy().mode, Mode::Maneuver);
  }
  // Returns the number of healthy cycles until the mode is `m` again (cap 100).
  int cycles_until(Mode m) {
    for (int i = 1; i <= 100; ++i) {
      if (step_healthy().mode == m) return i;
    }
    return -1;
  }
};

TEST(ControllerModes, BootSendsNothingUntilAHealthySampleArrives) {
  Rig r;
  for (int i = 0; i < 20; ++i) {
    const ControllerOutput o = r.step_empty();
    EXPECT_EQ(o.mode, Mode::Boot);
    EXPECT_FALSE(o.setpoint_valid);
    EXPECT_EQ(o.fault_flags, 0) << "no staleness before the first sample";
  }
  const ControllerOutput o = r.step_healthy();
  EXPECT_EQ(o.mode, Mode::Standby);
  EXPECT_FALSE(o.setpoint_valid) << "STANDBY with no previous command sends nothing";
}

TEST(ControllerModes, BootIgnoresInvalidFirstSamples) {
  Rig r;
  SensedInput bad = r.healthy();
  bad.x.theta_rad = kNaN;
  EXPECT_EQ(r.step(bad).mode, Mode::Boot);
  EXPECT_EQ(r.ctl.counters().samples_rejected, 1u);
  EXPECT_EQ(r.step_healthy().mode, Mode::Standby);
}

TEST(ControllerModes, InitialManeuverStartsOneCycleAfterStandby) {
  Rig r(ModeRequest::Maneuver);
  EXPECT_EQ(r.step_healthy().mode, Mode::Standby);
  const ControllerOutput o = r.step_healthy();
  EXPECT_EQ(o.mode, Mode::Maneuver);
  EXPECT_TRUE(o.setpoint_valid);
  // At rest at -82.82 deg toward -14.08 deg the law asks for a finite positive resistance.
  EXPECT_GT(o.command.res_u_ohm, 0.0);
  EXPECT_EQ(o.saturation, Saturation::None);
}

TEST(ControllerModes, InitialStandbyWaitsForTheOperator) {
  Rig r(ModeRequest::Standby);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(r.step_healthy().mode, Mode::Standby);
  OperatorRequest q;
  q.mode = ModeRequest::Hold;
  EXPECT_EQ(r.ctl.request(q), RequestResult::Accepted);
  const ControllerOutput o = r.step_healthy();
  EXPECT_EQ(o.mode, Mode::Hold);
  EXPECT_NEAR(o.command.res_u_ohm, 545.38, 0.01) << "HOLD commands Res_u* of -14.08 deg";
}

TEST(ControllerModes, HoldManeuverStandbyTransitionsByRequest) {
  Rig r(ModeRequest::Hold);
  r.step_healthy();
  EXPECT_EQ(r.step_healthy().mode, Mode::Hold);
  OperatorRequest q;
  q.mode = ModeRequest::Maneuver;
  ASSERT_EQ(r.ctl.request(q), RequestResult::Accepted);
  EXPECT_EQ(r.step_healthy().mode, Mode::Maneuver);
  const double last = r.step_healthy().command.res_u_ohm;
  q.mode = ModeRequest::Standby;
  ASSERT_EQ(r.ctl.request(q), RequestResult::Accepted);
  const ControllerOutput o = r.step_healthy();
  EXPECT_EQ(o.mode, Mode::Standby);
  EXPECT_TRUE(o.setpoint_valid);
  EXPECT_DOUBLE_EQ(o.command.res_u_ohm, last) << "STANDBY freezes the last command";
  q.mode = ModeRequest::Hold;
  ASSERT_EQ(r.ctl.request(q), RequestResult::Accepted);
  EXPECT_EQ(r.step_healthy().mode, Mode::Hold);
}

// One corrupted cycle -> SAFE in that same cycle (latency 1), back to MANEUVER after exactly
// recover_cycles healthy samples.
struct FaultCase {
  const char* name;
  uint8_t bit;
  void (*corrupt)(SensedInput&, Rig&);
};

class SingleCycleFault : public ::testing::TestWithParam<FaultCase> {};

TEST_P(SingleCycleFault, DetectedInOneCycleAndRecoveredAfterRecoverCycles) {
  const FaultCase& fc = GetParam();
  Rig r;
  r.to_maneuver();
  for (int i = 0; i < 5; ++i) ASSERT_EQ(r.step_healthy().mode, Mode::Maneuver);
  SensedInput in = r.healthy();
  fc.corrupt(in, r);
  const ControllerOutput o = r.step(in);
  EXPECT_EQ(o.mode, Mode::Safe) << fc.name;
  EXPECT_NE(o.fault_flags & fc.bit, 0) << fc.name;
  EXPECT_TRUE(o.setpoint_valid);
  EXPECT_NEAR(o.command.res_u_ohm, 545.38, 0.01) << "SAFE holds the target's Res_u*";
  EXPECT_EQ(r.ctl.counters().safe_entries, 1u);
  EXPECT_EQ(r.ctl.counters().fault_events[static_cast<size_t>(std::countr_zero(fc.bit))], 1u);
  // A time-shift fault leaves the new (shifted) time base: keep feeding from there.
  EXPECT_EQ(r.cycles_until(Mode::Maneuver), static_cast<int>(r.lim.recover_cycles)) << fc.name;
  EXPECT_EQ(r.ctl.counters().recoveries, 1u);
}

INSTANTIATE_TEST_SUITE_P(
    Faults, SingleCycleFault,
    ::testing::Values(
        FaultCase{"nan_theta", kFaultInvalid, [](SensedInput& in, Rig&) { in.x.theta_rad = kNaN; }},
        FaultCase{"nan_rate", kFaultInvalid, [](SensedInput& in, Rig&) { in.x.rate_rad_s = kNaN; }},
        FaultCase{"inf_time", kFaultInvalid,
                  [](SensedInput& in, Rig&) { in.sample_time_s = kInf; }},
        FaultCase{"theta_out_of_range", kFaultInvalid,
                  [](SensedInput& in, Rig&) { in.x.theta_rad = 4.0; }},
        FaultCase{"rate_beyond_bound", kFaultInvalid,
                  [](SensedInput& in, Rig&) { in.x.rate_rad_s = 0.02; }},
        FaultCase{"time_backwards", kFaultTime,
                  [](SensedInput& in, Rig& r) {
                    in.sample_time_s -= 5.0;
                    r.k -= 5;  // the plant restarted its clock 5 s back; continue from there
                  }},
        FaultCase{"time_not_advancing", kFaultTime,
                  [](SensedInput& in, Rig& r) {
                    in.sample_time_s -= 1.0;
                    r.k -= 1;
                  }},
        FaultCase{"time_jump_ahead", kFaultTime,
                  [](SensedInput& in, Rig&) {
                    // one sample 100 s ahead (beyond time_jump_cycles = 30): a forged or
                    // corrupted clock; the plant's own clock goes on from where it was
                    in.sample_time_s += 100.0;
                  }},
        FaultCase{"angle_step", kFaultJump,  // e.g. a bias step: one event, then accepted
                  [](SensedInput& in, Rig& r) {
                    r.theta += deg_to_rad(10.0);
                    in.x.theta_rad = r.theta;
                  }},
        FaultCase{"e2e_rejected_frame", kFaultE2e, [](SensedInput& in, Rig&) { in.e2e_rejected = 1; }},
        FaultCase{"plant_restart", kFaultHeartbeat,
                  [](SensedInput& in, Rig&) { in.plant_restarted = true; }}),
    [](const ::testing::TestParamInfo<FaultCase>& i) { return std::string(i.param.name); });

TEST(ControllerFaults, SequenceErrorsAreAdvisoryAndDoNotLeaveManeuver) {
  Rig r;
  r.to_maneuver();
  SensedInput in = r.healthy();
  in.e2e_sequence = 3;
  const ControllerOutput o = r.step(in);
  EXPECT_EQ(o.mode, Mode::Maneuver);
  EXPECT_NE(o.fault_flags & kFaultSequence, 0);
  EXPECT_EQ(r.ctl.counters().e2e_sequence_frames, 3u);
  EXPECT_EQ(r.ctl.counters().fault_events[6], 1u);
  EXPECT_EQ(r.step_healthy().fault_flags, 0);
}

TEST(ControllerFaults, AForgedFarFutureTimeIsNotAcceptedNorTakenAsTheReference) {
  // A burst of three equal far-future times (as the campaign's forged SensorTime frames):
  // each is a time fault whose time is not accepted; the genuine samples after them are
  // checked against the last plausible sample, so they are plausible at once and the
  // controller recovers after recover_cycles, its clock never moved.
  Rig r;
  r.to_maneuver();
  for (int i = 0; i < 5; ++i) ASSERT_EQ(r.step_healthy().mode, Mode::Maneuver);
  for (int i = 0; i < 3; ++i) {
    SensedInput forged = r.healthy();
    forged.sample_time_s = 6.0e7;
    const ControllerOutput o = r.step(forged);
    EXPECT_EQ(o.mode, Mode::Safe);
    EXPECT_NE(o.fault_flags & kFaultTime, 0);
    EXPECT_FALSE(o.sample_time_plausible) << "forged sample " << i;
    EXPECT_FALSE(o.sample_used);
  }
  EXPECT_EQ(r.ctl.counters().time_jumps_ahead, 3u);
  EXPECT_EQ(r.ctl.counters().time_rereferences, 0u);
  const ControllerOutput next = r.step_healthy();
  EXPECT_TRUE(next.sample_time_plausible);
  EXPECT_TRUE(next.sample_used);
  EXPECT_EQ(next.fault_flags & kFaultTime, 0) << "the genuine clock is still the reference";
  EXPECT_EQ(r.ctl.counters().safe_entries, 1u);
  EXPECT_EQ(r.cycles_until(Mode::Maneuver), static_cast<int>(r.lim.recover_cycles) - 1);
  EXPECT_EQ(r.ctl.counters().fault_events[static_cast<size_t>(std::countr_zero(
                static_cast<unsigned>(kFaultTime)))],
            1u);
}

TEST(ControllerFaults, AClockThatReallyMovedAheadIsFollowedOnlyAfterConfirmingSamples) {
  // The plant's clock jumps 100 s ahead and stays there: time faults (not accepted) until
  // time_jump_confirm_samples consecutive samples agree with it, then it is the reference.
  Rig r;
  r.to_maneuver();
  r.k += 100;
  const uint32_t n = r.lim.time_jump_confirm_samples;
  ASSERT_GE(n, 2u);
  for (uint32_t i = 1; i < n; ++i) {
    const ControllerOutput o = r.step_healthy();
    EXPECT_EQ(o.mode, Mode::Safe);
    EXPECT_NE(o.fault_flags & kFaultTime, 0) << "sample " << i << " on the new clock";
    EXPECT_FALSE(o.sample_time_plausible) << "sample " << i;
  }
  EXPECT_EQ(r.ctl.counters().time_rereferences, 0u);
  const ControllerOutput confirmed = r.step_healthy();
  EXPECT_TRUE(confirmed.sample_time_plausible) << "the n-th agreeing sample: the new reference";
  EXPECT_NE(confirmed.fault_flags & kFaultTime, 0);
  EXPECT_EQ(r.ctl.counters().time_rereferences, 1u);
  const ControllerOutput after = r.step_healthy();
  EXPECT_EQ(after.fault_flags & kFaultTime, 0);
  EXPECT_TRUE(after.sample_used);
  EXPECT_EQ(r.cycles_until(Mode::Maneuver), static_cast<int>(r.lim.recover_cycles) - 1);
}

TEST(ControllerFaults, FarFutureTimesThatDoNotAgreeWithEachOtherNeverBecomeTheReference) {
  // Forged times that stand still or jump about (each not a plausible successor of the one
  // before) restart the confirmation every time: never re-referenced, never accepted.
  Rig r;
  r.to_maneuver();
  for (int i = 0; i < 50; ++i) {
    SensedInput forged = r.healthy();
    forged.sample_time_s = (i % 2 == 0) ? 6.0e7 : 3.0e7;
    const ControllerOutput o = r.step(forged);
    EXPECT_FALSE(o.sample_time_plausible);
  }
  EXPECT_EQ(r.ctl.counters().time_rereferences, 0u);
  EXPECT_EQ(r.ctl.counters().time_jumps_ahead, 50u);
  const ControllerOutput o = r.step_healthy();
  EXPECT_TRUE(o.sample_time_plausible) << "the genuine clock, 50 s on: within the window";
}

TEST(ControllerFaults, ConfirmingOneSampleAheadIsTheOldImmediateReReference) {
  SafetyParams lim{};
  lim.time_jump_confirm_samples = 1;
  Physics ph{default_params()};
  Controller ctl(ph, lim, ModeRequest::Hold);
  SensedInput in;
  in.has_sample = true;
  in.x = TetherState{kFrom, 0.0};
  double t = 0.0;
  for (int i = 0; i < 3; ++i, t += 1.0) {
    in.sample_time_s = t;
    ctl.step(in, 1.0);
  }
  in.sample_time_s = t + 100.0;
  const ControllerOutput o = ctl.step(in, 1.0);
  EXPECT_NE(o.fault_flags & kFaultTime, 0);
  EXPECT_TRUE(o.sample_time_plausible);
  EXPECT_EQ(ctl.counters().time_rereferences, 1u);
  in.sample_time_s = t + 101.0;
  EXPECT_EQ(ctl.step(in, 1.0).fault_flags & kFaultTime, 0);
}

TEST(ControllerFaults, SmallSchedulingTimeShiftsAreNotTimeFaults) {
  // Real time at a high scale: the plant's clock may run up to time_jump_cycles periods ahead of
  // what the controller saw elapse (the plant caught up after being descheduled).
  Rig r;
  r.to_maneuver();
  r.k += 20;
  EXPECT_EQ(r.step_healthy().mode, Mode::Maneuver);
}

TEST(ControllerFaults, AngleJumpRecoveryNeedsTheJumpBackToo) {
  // A one-sample spike is two inconsistent steps (out and back): SAFE on the first, the
  // second resets the healthy streak, then recover_cycles healthy samples.
  Rig r;
  r.to_maneuver();
  SensedInput spike = r.healthy();
  spike.x.theta_rad += deg_to_rad(10.0);
  EXPECT_EQ(r.step(spike).mode, Mode::Safe);
  const ControllerOutput back = r.step_healthy();
  EXPECT_EQ(back.mode, Mode::Safe);
  EXPECT_NE(back.fault_flags & kFaultJump, 0);
  EXPECT_EQ(r.cycles_until(Mode::Maneuver), static_cast<int>(r.lim.recover_cycles));
}

TEST(ControllerFaults, StaleDetectedAfterExactlyStaleCycles) {
  Rig r;
  r.to_maneuver();
  for (uint32_t i = 1; i < r.lim.stale_cycles; ++i) {
    const ControllerOutput o = r.step_empty();
    EXPECT_EQ(o.mode, Mode::Maneuver) << "missing sample " << i << " is not yet stale";
    EXPECT_EQ(o.fault_flags, 0);
  }
  const ControllerOutput o = r.step_empty();
  EXPECT_EQ(o.mode, Mode::Safe) << "stale on missing sample " << r.lim.stale_cycles;
  EXPECT_NE(o.fault_flags & kFaultStale, 0);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(r.step_empty().mode, Mode::Safe);
  EXPECT_EQ(r.cycles_until(Mode::Maneuver), static_cast<int>(r.lim.recover_cycles));
}

TEST(ControllerFaults, StaleIsSimulationTimeNotCycles) {
  // With slips the loop passes dt = (1 + missed) periods: one call of 3 periods is stale.
  Rig r;
  r.to_maneuver();
  SensedInput none;
  EXPECT_EQ(r.ctl.step(none, 2.0).mode, Mode::Maneuver);
  EXPECT_EQ(r.ctl.step(none, 1.0).mode, Mode::Safe);
}

TEST(ControllerFaults, HeartbeatLossHoldsSafeUntilBackAndHealthy) {
  Rig r;
  r.to_maneuver();
  SensedInput in = r.healthy();
  in.plant_alive = false;
  const ControllerOutput o = r.step(in);
  EXPECT_EQ(o.mode, Mode::Safe);
  EXPECT_NE(o.fault_flags & kFaultHeartbeat, 0);
  for (int i = 0; i < 30; ++i) {
    in = r.healthy();
    in.plant_alive = false;
    EXPECT_EQ(r.step(in).mode, Mode::Safe);
  }
  EXPECT_EQ(r.cycles_until(Mode::Maneuver), static_cast<int>(r.lim.recover_cycles));
}

TEST(ControllerFaults, FaultInHoldAndStandbyReturnsToThatMode) {
  for (ModeRequest m : {ModeRequest::Hold, ModeRequest::Standby}) {
    Rig r(m);
    r.step_healthy();
    const Mode before = r.step_healthy().mode;
    SensedInput in = r.healthy();
    in.e2e_rejected = 2;
    EXPECT_EQ(r.step(in).mode, Mode::Safe);
    EXPECT_EQ(r.cycles_until(before), static_cast<int>(r.lim.recover_cycles));
    EXPECT_EQ(r.ctl.counters().e2e_rejected_frames, 2u);
  }
}

TEST(ControllerFaults, HealthyStreakIsResetByEveryFault) {
  Rig r;
  r.to_maneuver();
  SensedInput in = r.healthy();
  in.e2e_rejected = 1;
  r.step(in);
  for (uint32_t i = 0; i + 1 < r.lim.recover_cycles; ++i) EXPECT_EQ(r.step_healthy().mode, Mode::Safe);
  in = r.healthy();
  in.e2e_rejected = 1;
  EXPECT_EQ(r.step(in).mode, Mode::Safe);
  EXPECT_EQ(r.cycles_until(Mode::Maneuver), static_cast<int>(r.lim.recover_cycles));
}

TEST(ControllerFaults, ManualSafeStaysUntilRequested) {
  Rig r;
  r.to_maneuver();
  OperatorRequest q;
  q.mode = ModeRequest::Safe;
  ASSERT_EQ(r.ctl.request(q), RequestResult::Accepted);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(r.step_healthy().mode, Mode::Safe);
  EXPECT_TRUE(r.ctl.manual_safe());
  q.mode = ModeRequest::Maneuver;
  ASSERT_EQ(r.ctl.request(q), RequestResult::Accepted);
  EXPECT_EQ(r.step_healthy().mode, Mode::Maneuver) << "healthy: leaves manual SAFE at once";
}

TEST(ControllerFaults, RequestDuringAutoSafeBecomesTheResumeMode) {
  Rig r;
  r.to_maneuver();
  SensedInput in = r.healthy();
  in.plant_restarted = true;
  ASSERT_EQ(r.step(in).mode, Mode::Safe);
  OperatorRequest q;
  q.mode = ModeRequest::Hold;
  ASSERT_EQ(r.ctl.request(q), RequestResult::Accepted);
  EXPECT_EQ(r.ctl.mode(), Mode::Safe) << "a fault is still being recovered from";
  EXPECT_EQ(r.cycles_until(Mode::Hold), static_cast<int>(r.lim.recover_cycles));
}

TEST(ControllerRequests, InvalidRequestsAreRejectedCountedAndChangeNothing) {
  Rig r;
  r.to_maneuver();
  const double target0 = r.ctl.target_rad();
  const double wn0 = r.ctl.wn_rad_s();
  struct Bad {
    OperatorRequest q;
    RequestResult why;
  };
  auto target = [](double rad) {
    OperatorRequest q;
    q.set_target = true;
    q.target_rad = rad;
    return q;
  };
  auto gains = [](double wn, double zeta) {
    OperatorRequest q;
    q.set_gains = true;
    q.wn_rad_s = wn;
    q.zeta = zeta;
    return q;
  };
  OperatorRequest bad_mode;
  bad_mode.mode = static_cast<ModeRequest>(7);
  OperatorRequest mixed = target(deg_to_rad(-20.0));  // valid target + bad gains: all rejected
  mixed.set_gains = true;
  mixed.wn_rad_s = kNaN;
  mixed.zeta = 1.0;
  const Bad cases[] = {
      {OperatorRequest{}, RequestResult::Empty},
      {bad_mode, RequestResult::BadMode},
      {target(kNaN), RequestResult::BadTarget},
      {target(kInf), RequestResult::BadTarget},
      {target(deg_to_rad(200.0)), RequestResult::BadTarget},
      {target(deg_to_rad(-90.0)), RequestResult::BadTarget},   // no finite resistance
      {target(deg_to_rad(45.0)), RequestResult::BadTarget},    // would need Res_u < 0
      {target(deg_to_rad(-0.001)), RequestResult::BadTarget},  // beyond res_u_max
      {target(deg_to_rad(-88.5)), RequestResult::BadTarget},   // unstable branch near -90
      {gains(kNaN, 1.0), RequestResult::BadGains},
      {gains(0.0, 1.0), RequestResult::BadGains},
      {gains(-1e-4, 1.0), RequestResult::BadGains},
      {gains(1.0, 1.0), RequestResult::BadGains},
      {gains(1.7e-4, 0.0), RequestResult::BadGains},
      {gains(1.7e-4, 100.0), RequestResult::BadGains},
      {mixed, RequestResult::BadGains},
  };
  uint64_t n = 0;
  for (const Bad& b : cases) {
    EXPECT_EQ(r.ctl.request(b.q), b.why) << "case " << n;
    ++n;
    EXPECT_EQ(r.ctl.counters().requests_rejected, n);
    EXPECT_EQ(r.ctl.target_rad(), target0);
    EXPECT_EQ(r.ctl.wn_rad_s(), wn0);
    EXPECT_EQ(r.step_healthy().mode, Mode::Maneuver);
  }
  EXPECT_EQ(r.ctl.counters().requests_accepted, 0u);
}

TEST(ControllerRequests, ValidTargetAndGainsApplyAtomically) {
  Rig r;
  r.to_maneuver();
  OperatorRequest q;
  q.set_target = true;
  q.target_rad = deg_to_rad(-165.93);
  q.set_gains = true;
  q.wn_rad_s = 1e-4;
  q.zeta = 2.0;
  ASSERT_EQ(r.ctl.request(q), RequestResult::Accepted);
  EXPECT_DOUBLE_EQ(r.ctl.target_rad(), q.target_rad);
  EXPECT_NEAR(r.ctl.target_res_u_ohm(), 545.39, 0.02);
  EXPECT_DOUBLE_EQ(r.ctl.gains().k1_per_s, 2.0 * 2.0 * 1e-4);
  EXPECT_DOUBLE_EQ(r.ctl.gains().k2_per_s2, 1e-8);
  EXPECT_EQ(r.step_healthy().target_rad, q.target_rad);
}

TEST(ControllerTargets, CheckTargetMatchesTheEquilibriumResistances) {
  const Physics ph{Params{}};
  const struct {
    double deg, ohm, tol;
  } refs[] = {{-14.08, 545.38, 0.01}, {-165.93, 545.39, 0.01}, {-82.82, 101.14, 0.05},
              {-100.0, 101.57, 0.05}, {-176.0, 2009.1, 0.5}};
  for (const auto& ref : refs) {
    const TargetCheck tc = check_target(ph, deg_to_rad(ref.deg));
    EXPECT_TRUE(tc.ok) << ref.deg << ": " << tc.reason;
    EXPECT_NEAR(tc.res_u_ohm, ref.ohm, ref.tol) << ref.deg;
  }
}

TEST(ControllerOutputGuard, NoStepAllocates) {
  Rig r;
  SensedInput in = r.healthy();
  r.step(in);  // BOOT -> STANDBY (first calls may touch lazily initialised statics)
  const uint64_t before = g_allocs.load();
  for (int i = 0; i < 2000; ++i) {
    in = r.healthy();
    in.x.theta_rad = kFrom + 1e-4 * std::sin(i * 0.01);
    if (i % 97 == 0) in.e2e_rejected = 1;
    if (i % 131 == 0) in.x.rate_rad_s = kNaN;
    if (i % 173 == 0) in.has_sample = false;
    r.step(in);
  }
  EXPECT_EQ(g_allocs.load() - before, 0u) << "Controller::step allocated";
  EXPECT_GT(r.ctl.counters().safe_entries, 5u);
  EXPECT_GT(r.ctl.counters().recoveries, 5u);
}

// ----- the default: the estimator on -------------------------------------------------------

// A controller with the default parameters (estimator.enabled = 1) closed around a truth that
// moves: the tether integrated (RK4, 1 s) under the commands the controller sends, sampled
// exactly, with the plant's actuator report of the applied resistance every cycle (as the rig
// does). A tether at rest that does not follow the commands would be a sensor fault for the
// estimator, so the raw-sample Rig above cannot serve here.
struct EstRig {
  Params p;
  Physics ph;
  SafetyParams lim{};
  Controller ctl;
  TetherState x{kFrom, 0.0};
  ResistorInput u;
  double t = 0.0;
  double dt = 10.0;  // the campaign's cycle

  static Params with(const std::function<void(Params&)>& f) {
    Params q;
    if (f) f(q);
    return q;
  }
  explicit EstRig(ModeRequest initial = ModeRequest::Maneuver, const std::function<void(Params&)>& tune = {})
      : p(with([&tune](Params& q) {
          q.controller.period_s = 10.0;
          if (tune) tune(q);
        })),
        ph(p),
        ctl(ph, lim, initial) {
    u = ResistorInput{false, equilibrium_resistance(ph, kFrom).res_u_ohm};
  }
  SensedInput healthy() const {
    SensedInput in;
    in.has_sample = true;
    in.sample_counter = static_cast<uint32_t>(std::llround(t));
    in.sample_time_s = t;
    in.x = x;
    in.has_actuator = true;
    in.res_applied_ohm = u.open_circuit ? 0.0 : u.res_u_ohm;
    in.open_circuit = u.open_circuit;
    return in;
  }
  SensedInput empty() const {
    SensedInput in = healthy();
    in.has_sample = false;
    return in;
  }
  // One cycle on `in`; then the truth moves by dt under the command.
  ControllerOutput step(const SensedInput& in) {
    const ControllerOutput o = ctl.step(in, t == 0.0 ? 0.0 : dt);
    if (o.setpoint_valid) u = o.command;
    x = rk4_step(ph, t, x, u, dt);
    t += dt;
    return o;
  }
  ControllerOutput step_healthy() { return step(healthy()); }
  ControllerOutput step_empty() { return step(empty()); }
  // Into MANEUVER, then 10000 s of it (the campaign's injection time): early on only
  // theta2 + bias is known (sigma(theta2) starts at 0.57 deg and is still 0.058 deg after
  // 5000 s, above the coast bound: an isolation then coasts under the start-up rule of
  // firmware/fdi.hpp); the maneuver's motion separates the two.
  void to_maneuver() {
    ASSERT_TRUE(ctl.estimator_enabled()) << "the default is the estimator";
    ASSERT_EQ(step_healthy().mode, Mode::Standby);
    ASSERT_EQ(step_healthy().mode, Mode::Maneuver);
    for (int i = 0; i < 1000; ++i) ASSERT_EQ(step_healthy().mode, Mode::Maneuver);
    ASSERT_LT(ctl.estimator()->sigma_theta_rad(), p.estimator.fdi_coast_sigma_theta_rad);
  }
  // |estimate - truth| of the output of the cycle just run (truth before it moved on).
  static double est_error(const ControllerOutput& o, const TetherState& truth) {
    return std::fabs(wrap_angle_rad(o.theta_hat_rad - truth.theta_rad));
  }
};

TEST(ControllerEstimatorOn, TheEstimatorIsTheDefaultAndBootsOnTheFirstGoodSample) {
  EXPECT_EQ(Params{}.estimator.enabled, 1u);
  EstRig r;
  EXPECT_EQ(r.ctl.estimator(), nullptr) << "no estimate before a sample";
  const ControllerOutput o = r.step_healthy();
  EXPECT_EQ(o.mode, Mode::Standby);
  ASSERT_NE(r.ctl.estimator(), nullptr);
  EXPECT_TRUE(o.estimator_running);
  EXPECT_TRUE(o.estimating);
  EXPECT_DOUBLE_EQ(o.theta_hat_rad, kFrom) << "started from that sample";
}

struct EstFaultCase {
  const char* name;
  uint16_t bit;
  bool sample_used;  // the FDI still uses this cycle's sample (a frame fault beside a good sample)
  void (*corrupt)(SensedInput&);
};

class SingleCycleFaultWithEstimator : public ::testing::TestWithParam<EstFaultCase> {};

TEST_P(SingleCycleFaultWithEstimator, FlaggedInOneCycleRiddenThroughInManeuverWithoutAJump) {
  const EstFaultCase& fc = GetParam();
  EstRig r;
  r.to_maneuver();
  SensedInput in = r.healthy();
  fc.corrupt(in);
  const TetherState truth = r.x;
  const ControllerOutput o = r.step(in);
  EXPECT_NE(o.fault_flags & fc.bit, 0) << fc.name << ": detected in the cycle it arrives (latency 1)";
  EXPECT_EQ(o.mode, Mode::Maneuver) << fc.name << ": no SAFE, the FDI decides";
  EXPECT_EQ(o.sample_used, fc.sample_used) << fc.name;
  EXPECT_EQ(o.sensor_health, fc.sample_used ? SensorHealth::Trusted : SensorHealth::Suspect) << fc.name;
  EXPECT_TRUE(o.estimating) << fc.name << ": one bad sample is not an isolation (persist 3)";
  EXPECT_LT(EstRig::est_error(o, truth), 1e-5) << fc.name << ": the estimate did not follow the bad sample";
  for (int i = 0; i < 50; ++i) {
    const TetherState tr = r.x;
    const ControllerOutput n = r.step_healthy();
    ASSERT_EQ(n.mode, Mode::Maneuver) << fc.name << " cycle " << i;
    ASSERT_EQ(n.sensor_health, SensorHealth::Trusted) << fc.name << " cycle " << i;
    ASSERT_LT(EstRig::est_error(n, tr), 1e-5) << fc.name << " cycle " << i;
  }
  EXPECT_EQ(r.ctl.counters().safe_entries, 0u) << fc.name;
  EXPECT_EQ(r.ctl.counters().coast_cycles, 0u) << fc.name;
  EXPECT_EQ(r.ctl.fdi().counters().isolations, 0u) << fc.name;
}

INSTANTIATE_TEST_SUITE_P(
    Faults, SingleCycleFaultWithEstimator,
    ::testing::Values(
        EstFaultCase{"nan_theta", kFaultInvalid, false, [](SensedInput& in) { in.x.theta_rad = kNaN; }},
        EstFaultCase{"nan_rate", kFaultInvalid, false, [](SensedInput& in) { in.x.rate_rad_s = kNaN; }},
        EstFaultCase{"inf_time", kFaultInvalid, false, [](SensedInput& in) { in.sample_time_s = kInf; }},
        EstFaultCase{"theta_out_of_range", kFaultInvalid, false, [](SensedInput& in) { in.x.theta_rad = 4.0; }},
        EstFaultCase{"rate_beyond_bound", kFaultInvalid, false, [](SensedInput& in) { in.x.rate_rad_s = 0.02; }},
        EstFaultCase{"time_not_advancing", kFaultTime, false, [](SensedInput& in) { in.sample_time_s -= 10.0; }},
        EstFaultCase{"time_jump_ahead", kFaultTime, false,  // 100 periods: beyond time_jump_cycles
                     [](SensedInput& in) { in.sample_time_s += 1000.0; }},
        EstFaultCase{"angle_spike", kFaultJump, false,
                     [](SensedInput& in) { in.x.theta_rad += deg_to_rad(10.0); }},
        EstFaultCase{"e2e_rejected_frame", kFaultE2e, true, [](SensedInput& in) { in.e2e_rejected = 1; }}),
    [](const ::testing::TestParamInfo<EstFaultCase>& i) { return std::string(i.param.name); });

TEST(ControllerEstimatorOn, APlantRestartStillGoesToSafeAndRestartsTheFilter) {
  EstRig r;
  r.to_maneuver();
  SensedInput in = r.healthy();
  in.plant_restarted = true;
  const ControllerOutput o = r.step(in);
  EXPECT_EQ(o.mode, Mode::Safe);
  EXPECT_NE(o.fault_flags & kFaultHeartbeat, 0);
  EXPECT_EQ(r.ctl.counters().estimator_restarts, 1u);
  int n = 0;
  while (r.step_healthy().mode != Mode::Maneuver && n < 100) ++n;
  EXPECT_EQ(n + 1, static_cast<int>(r.lim.recover_cycles))
      << "recover_cycles samples used by the restarted filter, then the gate";
}

TEST(ControllerEstimatorOn, ADropoutCoastsAfterThePersistenceCountAndRecoversAfterTheRecoverCount) {
  EstRig r;
  r.to_maneuver();
  const uint32_t persist = r.p.estimator.fdi_persist_samples;
  const uint32_t recover = r.p.estimator.fdi_recover_samples;
  for (uint32_t i = 1; i <= 400; ++i) {
    const ControllerOutput o = r.step_empty();
    ASSERT_EQ(o.mode, Mode::Maneuver) << "missing sample " << i;
    if (i < persist) {
      EXPECT_TRUE(o.estimating) << "missing sample " << i;
      EXPECT_EQ(o.sensor_health, SensorHealth::Suspect);
    } else {
      ASSERT_TRUE(o.coasting) << "isolated on missing sample " << persist << ", at " << i;
      EXPECT_EQ(o.sensor_health, SensorHealth::Isolated);
    }
    if (i >= r.lim.stale_cycles) {
      EXPECT_NE(o.fault_flags & kFaultStale, 0) << "still reported";
    }
    EXPECT_LE(o.sigma_theta_rad, r.p.estimator.fdi_coast_sigma_theta_rad);
  }
  uint32_t back = 0;
  ControllerOutput o;
  const double sigma_coasted = r.ctl.estimator()->sigma_theta_rad();
  do {
    const TetherState tr = r.x;
    o = r.step_healthy();
    ++back;
    ASSERT_EQ(o.mode, Mode::Maneuver);
    ASSERT_LT(EstRig::est_error(o, tr), 3.0 * sigma_coasted) << "no jump while it is tested";
  } while (o.coasting && back < 1000);
  EXPECT_EQ(back, recover) << "trusted again after fdi_recover_samples consistent samples";
  EXPECT_TRUE(o.estimating);
  EXPECT_EQ(r.ctl.counters().safe_entries, 0u);
  EXPECT_GE(r.ctl.counters().coast_cycles, 400u - persist + 1u);
  EXPECT_EQ(r.ctl.fdi().counters().recoveries, 1u);
}

TEST(ControllerEstimatorOn, AnEndlessDropoutCoastsUntilSigmaPassesTheBoundThenSafeLatched) {
  // The default tuning: sigma(theta2) passes the 0.05 deg bound after about 9 h of coasting.
  EstRig r;
  r.to_maneuver();
  const double bound = r.p.estimator.fdi_coast_sigma_theta_rad;
  double prev_sigma = 0.0;
  int safe_at = -1;
  for (int i = 1; i <= 20000 && safe_at < 0; ++i) {
    const ControllerOutput o = r.step_empty();
    if (o.mode == Mode::Safe) {
      safe_at = i;
      EXPECT_GT(o.sigma_theta_rad, bound) << "SAFE only once sigma passed the bound";
      EXPECT_LE(prev_sigma, bound) << "and not later than that";
    } else {
      ASSERT_EQ(o.mode, Mode::Maneuver);
      if (i >= static_cast<int>(r.p.estimator.fdi_persist_samples)) {
        ASSERT_TRUE(o.coasting) << i;
      }
    }
    prev_sigma = o.sigma_theta_rad;
  }
  ASSERT_GT(safe_at, 0) << "sigma never passed the bound";
  std::printf("endless dropout from 10000 s: coasted %d cycles of 10 s, then SAFE\n", safe_at);
  EXPECT_EQ(r.ctl.counters().fdi_safe_entries, 1u);
  for (int i = 0; i < 100; ++i) ASSERT_EQ(r.step_empty().mode, Mode::Safe) << "latched";
  // Samples back: the sensor is trusted again after fdi_recover_samples consistent samples
  // (or, should the prediction have drifted beyond the gate, the filter restarts from the
  // sample after as many threshold-checked ones: the last resort), then recover_cycles used
  // samples and the gate lead back to MANEUVER.
  int n = 0;
  ControllerOutput o;
  do {
    o = r.step_healthy();
    ++n;
  } while (o.mode != Mode::Maneuver && n < 1000);
  EXPECT_EQ(o.mode, Mode::Maneuver);
  std::printf("samples back after SAFE: MANEUVER after %d (gate deferred %llu cycles, restarts %llu)\n", n,
              static_cast<unsigned long long>(r.ctl.counters().resume_deferred_cycles),
              static_cast<unsigned long long>(r.ctl.counters().estimator_restarts));
  EXPECT_EQ(n, static_cast<int>(r.p.estimator.fdi_recover_samples + r.lim.recover_cycles +
                                r.ctl.counters().resume_deferred_cycles));
  EXPECT_EQ(r.ctl.counters().recoveries, 1u);
}

TEST(ControllerEstimatorOn, AHeartbeatLossWithGoodSamplesKeepsManeuver) {
  EstRig r;
  r.to_maneuver();
  for (int i = 0; i < 30; ++i) {
    SensedInput in = r.healthy();
    in.plant_alive = false;
    const ControllerOutput o = r.step(in);
    EXPECT_NE(o.fault_flags & kFaultHeartbeat, 0) << "reported";
    EXPECT_EQ(o.mode, Mode::Maneuver) << "the samples still agree with the estimate";
    EXPECT_TRUE(o.estimating);
  }
  EXPECT_EQ(r.ctl.counters().safe_entries, 0u);
}

TEST(ControllerEstimatorOn, ASensorFaultInHoldOrStandbyKeepsThatMode) {
  for (ModeRequest m : {ModeRequest::Hold, ModeRequest::Standby}) {
    EstRig r(m);
    r.step_healthy();
    const Mode before = r.step_healthy().mode;
    for (int i = 0; i < 5; ++i) r.step_healthy();
    SensedInput in = r.healthy();
    in.e2e_rejected = 2;
    EXPECT_EQ(r.step(in).mode, before);
    in = r.healthy();
    in.x.theta_rad = kNaN;
    EXPECT_EQ(r.step(in).mode, before);
    for (int i = 0; i < 20; ++i) EXPECT_EQ(r.step_healthy().mode, before);
    EXPECT_EQ(r.ctl.counters().safe_entries, 0u);
    EXPECT_EQ(r.ctl.counters().e2e_rejected_frames, 2u);
  }
}

TEST(ControllerEstimatorOn, ForgedFarFutureTimesAreMissingSamplesCoastedThroughAndRecovered) {
  EstRig r;
  r.to_maneuver();
  for (uint32_t i = 1; i <= 3; ++i) {
    SensedInput forged = r.healthy();
    forged.sample_time_s = 6.0e7;
    const ControllerOutput o = r.step(forged);
    EXPECT_NE(o.fault_flags & kFaultTime, 0);
    EXPECT_FALSE(o.sample_time_plausible);
    EXPECT_EQ(o.mode, Mode::Maneuver);
    EXPECT_EQ(o.coasting, i >= r.p.estimator.fdi_persist_samples) << "forged sample " << i;
  }
  uint32_t back = 0;
  ControllerOutput o;
  do {
    o = r.step_healthy();
    ++back;
    ASSERT_EQ(o.mode, Mode::Maneuver);
  } while (o.coasting && back < 1000);
  EXPECT_EQ(back, r.p.estimator.fdi_recover_samples);
  EXPECT_EQ(r.ctl.counters().time_rereferences, 0u);
  EXPECT_EQ(r.ctl.counters().safe_entries, 0u);
}

TEST(ControllerEstimatorOn, NoStepAllocates) {
  EstRig r;
  r.to_maneuver();
  const uint64_t before = g_allocs.load();
  for (int i = 0; i < 2000; ++i) {
    SensedInput in = r.healthy();
    if (i % 97 == 0) in.e2e_rejected = 1;
    if (i % 131 == 0) in.x.rate_rad_s = kNaN;
    if (i % 173 == 0) in.has_sample = false;
    if (i >= 1500 && i < 1600) in.has_sample = false;  // a coast
    r.step(in);
  }
  EXPECT_EQ(g_allocs.load() - before, 0u) << "Controller::step allocated with the estimator";
  EXPECT_GT(r.ctl.counters().coast_cycles, 90u);
  EXPECT_GT(r.ctl.estimator()->counters().updates, 1500u + 500u);
}

}  // namespace
}  // namespace tether::fw
