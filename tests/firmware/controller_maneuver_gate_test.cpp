// The MANEUVER gate (firmware/controller.hpp): every entry into MANEUVER, from any mode, passes
// the same check as leaving SAFE (rate below resume_rate_max_rad_s, inside the resume set, a
// re-planned reference). A tether left swinging by an auto SAFE, then HOLD and MANEUVER by the
// operator, or a STANDBY -> MANEUVER request, or a restart with the saved mode MANEUVER, never
// gets plain Eq. 13 on the swinging tether.
#include <gtest/gtest.h>

#include <cmath>

#include "common/physics.hpp"
#include "firmware/controller.hpp"

namespace tether::fw {
namespace {

// The raw-sample controller (estimator.enabled = 0): the gate is fed the samples below as they
// are, and a sensor fault sends to SAFE.
Params raw_params() {
  Params p;
  p.estimator.enabled = 0;
  return p;
}

// Self-consistent samples (theta advances by rate * dt) at a 1 s period.
struct Feed {
  Controller& ctl;
  TetherState x;
  double t = 0.0;
  uint32_t k = 0;
  bool alive = true;

  ControllerOutput step() {
    SensedInput in;
    in.has_sample = true;
    in.sample_counter = k++;
    in.sample_time_s = t;
    in.x = x;
    in.plant_alive = alive;
    const ControllerOutput o = ctl.step(in, 1.0);
    t += 1.0;
    x.theta_rad += x.rate_rad_s;
    return o;
  }
  // Steps n cycles; false when MANEUVER was seen.
  bool never_maneuver(int n) {
    for (int i = 0; i < n; ++i) {
      if (step().mode == Mode::Maneuver) return false;
    }
    return true;
  }
};

OperatorRequest mode_request(ModeRequest m) {
  OperatorRequest q;
  q.mode = m;
  return q;
}

constexpr double kSwingRadS = 3e-3;  // a tether left swinging by an open circuit

TEST(ManeuverGate, HoldThenManeuverAfterAnAutoSafeWithASwingingTetherWaitsForTheGate) {
  const Physics ph{raw_params()};
  Controller ctl(ph, SafetyParams{}, ModeRequest::Maneuver);
  Feed f{ctl, TetherState{deg_to_rad(-82.82), 0.0}};
  f.step();
  ASSERT_EQ(f.step().mode, Mode::Maneuver);
  // Heartbeat lost: auto SAFE; the tether swings meanwhile (one jump, then consistent).
  f.alive = false;
  f.x = TetherState{deg_to_rad(-60.0), kSwingRadS};
  ASSERT_EQ(f.step().mode, Mode::Safe);
  f.alive = true;
  for (int i = 0; i < 12; ++i) f.step();
  ASSERT_EQ(ctl.mode(), Mode::Safe) << "too fast to resume MANEUVER by itself";
  // The operator: HOLD, then MANEUVER.
  ASSERT_EQ(ctl.request(mode_request(ModeRequest::Hold)), RequestResult::Accepted);
  ASSERT_EQ(ctl.mode(), Mode::Hold);
  ASSERT_EQ(ctl.request(mode_request(ModeRequest::Maneuver)), RequestResult::Accepted);
  EXPECT_NE(ctl.mode(), Mode::Maneuver) << "the request bypassed the gate";
  EXPECT_TRUE(f.never_maneuver(5)) << "plain Eq. 13 on a swinging tether";
  EXPECT_EQ(ctl.mode(), Mode::Hold);
  EXPECT_EQ(ctl.operator_mode(), ModeRequest::Maneuver) << "the request is remembered";
  EXPECT_GE(ctl.counters().resume_deferred_cycles, 5u);
  // Slow again (below resume_rate_max_rad_s): MANEUVER through the gate, tracking a reference
  // that starts at the measured state.
  f.x.rate_rad_s = 1e-4;
  f.step();  // the rate change is one jump-free sample (within jump_tol)
  ControllerOutput o{};
  for (int i = 0; i < 3 && o.mode != Mode::Maneuver; ++i) o = f.step();
  ASSERT_EQ(o.mode, Mode::Maneuver);
  EXPECT_TRUE(o.tracking_reference);
  EXPECT_EQ(ctl.counters().maneuver_entries, 2u);
}

TEST(ManeuverGate, StandbyToManeuverOnASwingingTetherWaitsForTheGate) {
  const Physics ph{raw_params()};
  Controller ctl(ph, SafetyParams{}, ModeRequest::Standby);
  Feed f{ctl, TetherState{deg_to_rad(-60.0), kSwingRadS}};
  for (int i = 0; i < 3; ++i) ASSERT_EQ(f.step().mode, Mode::Standby);
  ASSERT_EQ(ctl.request(mode_request(ModeRequest::Maneuver)), RequestResult::Accepted);
  EXPECT_NE(ctl.mode(), Mode::Maneuver);
  EXPECT_TRUE(f.never_maneuver(10));
  EXPECT_EQ(ctl.mode(), Mode::Standby);
  // A request for another mode replaces the remembered MANEUVER.
  ASSERT_EQ(ctl.request(mode_request(ModeRequest::Hold)), RequestResult::Accepted);
  f.x.rate_rad_s = 0.0;
  EXPECT_TRUE(f.never_maneuver(5));
  EXPECT_EQ(ctl.mode(), Mode::Hold);
}

TEST(ManeuverGate, ARestartWithTheSavedModeManeuverOnASwingingTetherStaysInStandby) {
  const Physics ph{raw_params()};
  Controller ctl(ph, SafetyParams{}, ModeRequest::Maneuver);  // the state file said maneuver
  Feed f{ctl, TetherState{deg_to_rad(-60.0), kSwingRadS}};
  ASSERT_EQ(f.step().mode, Mode::Standby);
  EXPECT_TRUE(f.never_maneuver(20)) << "BOOT, STANDBY, MANEUVER unchecked";
  EXPECT_EQ(ctl.operator_mode(), ModeRequest::Maneuver);
}

TEST(ManeuverGate, ARestartDuringAutoSafeStartsInAutoSafeAndResumesThroughTheGate) {
  const Physics ph{raw_params()};
  Controller ctl(ph, SafetyParams{}, ModeRequest::Maneuver, /*start_in_auto_safe=*/true);
  EXPECT_EQ(ctl.mode(), Mode::Safe);
  EXPECT_TRUE(ctl.auto_safe());
  EXPECT_EQ(ctl.operator_mode(), ModeRequest::Maneuver);
  Feed f{ctl, TetherState{deg_to_rad(-60.0), kSwingRadS}};
  EXPECT_TRUE(f.never_maneuver(30));
  EXPECT_EQ(ctl.mode(), Mode::Safe);
  f.x.rate_rad_s = 1e-4;
  ControllerOutput o{};
  for (int i = 0; i < 15 && o.mode != Mode::Maneuver; ++i) o = f.step();
  ASSERT_EQ(o.mode, Mode::Maneuver);
  EXPECT_TRUE(o.tracking_reference);
  EXPECT_EQ(ctl.counters().recoveries, 1u);
}

TEST(ManeuverGate, AtRestTheInitialManeuverTracksTheNominalTrajectory) {
  const Physics ph{raw_params()};
  Controller ctl(ph, SafetyParams{}, ModeRequest::Maneuver);
  Feed f{ctl, TetherState{deg_to_rad(-82.82), 0.0}};
  f.step();
  const ControllerOutput o = f.step();
  ASSERT_EQ(o.mode, Mode::Maneuver);
  EXPECT_TRUE(o.tracking_reference);
  EXPECT_NEAR(o.reference_rad, deg_to_rad(-82.82), 1e-12) << "starts at the measured state";
  EXPECT_EQ(ctl.counters().resume_plans, 1u);
}

// Fig. 7 starts at rest at -176 deg, outside the resume set [-175, -5] deg: the set is widened
// to the start (the reference never goes nearer -180 deg than the tether already is), so the
// maneuver starts; the same state swinging towards -180 deg does not.
TEST(ManeuverGate, AStartOutsideTheResumeSetAtRestEntersWithTheSetWidenedToIt) {
  Params p;
  p.controller.target_deg = -100.0;
  p.controller.wn_rad_s = 1e-3;
  const Physics ph(p);
  Controller ctl(ph, SafetyParams{}, ModeRequest::Maneuver);
  Feed f{ctl, TetherState{deg_to_rad(-176.0), 0.0}};
  f.step();
  const ControllerOutput o = f.step();
  ASSERT_EQ(o.mode, Mode::Maneuver);
  EXPECT_TRUE(o.tracking_reference);
  EXPECT_NEAR(o.reference_rad, deg_to_rad(-176.0), 1e-12);

  Controller away(ph, SafetyParams{}, ModeRequest::Maneuver);
  Feed g{away, TetherState{deg_to_rad(-176.0), -1e-4}};  // towards -180 deg
  EXPECT_TRUE(g.never_maneuver(20));
}

}  // namespace
}  // namespace tether::fw
