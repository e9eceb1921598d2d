// SAFE -> MANEUVER resume: after a long SAFE the tether swings around the target; the
// controller re-plans a reference from the measured state (plan_resume) so the commanded error
// dynamics never ask for an excursion past the singular angles (0 / -180 deg), and resumes only
// from inside the resume set. Pure step tests and an in-process closed loop (common rk4_step,
// zero-order hold, as the rig in lockstep).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/control.hpp"
#include "common/equilibria.hpp"
#include "firmware/controller.hpp"
#include "tests/firmware/sensed_input.hpp"

namespace tether::fw {
namespace {

Params fig6_with_period(double period_s) {
  Params p;
  p.controller.target_deg = -14.08;
  p.controller.wn_rad_s = 1.7e-4;
  p.controller.zeta = 1.0;
  p.controller.period_s = period_s;
  p.estimator.enabled = 0;  // the raw-sample path: a sensor fault sends to SAFE, then the resume
  return p;
}

double eq_res(const Physics& ph, double th) {
  const ResistanceResult r = equilibrium_resistance(ph, th);
  EXPECT_TRUE(r.feasible);
  return r.res_u_ohm;
}

struct ResumeRun {
  double max_theta_after_resume_rad = -std::numeric_limits<double>::infinity();
  double min_theta_after_resume_rad = std::numeric_limits<double>::infinity();
  double final_theta_rad = 0.0;
  TetherState state_at_resume{};
  bool resumed = false;
  bool all_valid = true;
  Mode final_mode = Mode::Boot;
  uint64_t resume_plans = 0;
  uint64_t safe_entries = 0;
};

// Fig. 6 maneuver from rest at -82.82 deg; the plant heartbeat is reported lost in
// [fault_from_s, fault_to_s) (SAFE, plant still stepping: the tether swings under Res_u* of the
// target), then the run continues to the end.
ResumeRun closed_loop_with_safe(const Params& p, double fault_from_s, double fault_to_s,
                          double end_s) {
  const Physics ph(p);
  Controller ctl(ph, SafetyParams{}, ModeRequest::Maneuver);
  const double dt = p.controller.period_s;
  TetherState x{deg_to_rad(-82.82), 0.0};
  ResistorInput u{false, eq_res(ph, x.theta_rad)};
  ResumeRun run;
  bool was_safe = false;
  const auto n = static_cast<long>(std::llround(end_s / dt));
  for (long k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) * dt;
    SensedInput in = testing::sample_at(static_cast<uint32_t>(k), t, x);
    in.plant_alive = !(t >= fault_from_s && t < fault_to_s);
    const ControllerOutput o = ctl.step(in, dt);
    if (o.mode == Mode::Safe) was_safe = true;
    if (was_safe && o.mode == Mode::Maneuver && !run.resumed) {
      run.resumed = true;
      run.state_at_resume = x;
    }
    if (o.setpoint_valid) {
      if (!setpoint_in_range(o.command, p.actuator.res_u_max_ohm)) run.all_valid = false;
      u = o.command;
    }
    if (run.resumed) {
      run.max_theta_after_resume_rad = std::fmax(run.max_theta_after_resume_rad, x.theta_rad);
      run.min_theta_after_resume_rad = std::fmin(run.min_theta_after_resume_rad, x.theta_rad);
    }
    run.final_mode = o.mode;
    if (k < n) x = rk4_step(ph, t, x, u, dt);
  }
  run.final_theta_rad = x.theta_rad;
  run.resume_plans = ctl.counters().resume_plans;
  run.safe_entries = ctl.counters().safe_entries;
  return run;
}

TEST(ResumePlan, StartsAtTheMeasuredStateAndConvergesToTheTarget) {
  const double target = deg_to_rad(-14.08);
  const TetherState x{deg_to_rad(-30.0), 1.2e-3};  // swinging towards 0 deg, fast
  const ResumePlan pl = plan_resume(x, target, 1.7e-4, 8 * 1.7e-4, deg_to_rad(-175), deg_to_rad(-5));
  ASSERT_TRUE(pl.ok);
  const ReferencePoint r0 = resume_reference(pl, target, 0.0);
  EXPECT_DOUBLE_EQ(r0.r_rad, x.theta_rad);
  EXPECT_DOUBLE_EQ(r0.r_dot_rad_s, x.rate_rad_s);
  const ReferencePoint rend = resume_reference(pl, target, 40.0 / pl.wn_rad_s);
  EXPECT_NEAR(rend.r_rad, target, 1e-12);
  // The analytic extremum bounds a dense sampling of the reference, which stays in the set.
  double hi = -10;
  for (double tau = 0; tau < 30.0 / pl.wn_rad_s; tau += 1.0) {
    const ReferencePoint r = resume_reference(pl, target, tau);
    hi = std::fmax(hi, r.r_rad);
    // r'' is the derivative of r' (central difference).
    const double d = (resume_reference(pl, target, tau + 0.5).r_dot_rad_s -
                      resume_reference(pl, target, tau - 0.5).r_dot_rad_s);
    if (tau > 1.0) {
      ASSERT_NEAR(d, r.r_ddot_rad_s2, 1e-12);
    }
  }
  EXPECT_LE(hi, deg_to_rad(-5) + 1e-12);
  EXPECT_NEAR(hi, pl.extremum_rad, 1e-6);
  EXPECT_GT(pl.wn_rad_s, 1.7e-4) << "the nominal wn would overshoot past -5 deg";
}

TEST(ResumePlan, AtRestIsTheNominalErrorTrajectory) {
  const double target = deg_to_rad(-14.08);
  const TetherState x{deg_to_rad(-82.82), 0.0};
  const ResumePlan pl = plan_resume(x, target, 1.7e-4, 8 * 1.7e-4, deg_to_rad(-175), deg_to_rad(-5));
  ASSERT_TRUE(pl.ok);
  EXPECT_DOUBLE_EQ(pl.wn_rad_s, 1.7e-4);
  const double e0 = x.theta_rad - target;
  for (double t : {0.0, 1000.0, 10000.0, 50000.0}) {
    EXPECT_NEAR(resume_reference(pl, target, t).r_rad,
                target + e0 * (1 + 1.7e-4 * t) * std::exp(-1.7e-4 * t), 1e-12);
  }
}

TEST(ResumePlan, RefusesStatesOutsideTheSetOrWithoutASafeReference) {
  const double target = deg_to_rad(-14.08);
  const double lo = deg_to_rad(-175), hi = deg_to_rad(-5);
  EXPECT_FALSE(plan_resume({deg_to_rad(-2.0), 0.0}, target, 1.7e-4, 1.36e-3, lo, hi).ok);
  EXPECT_FALSE(plan_resume({deg_to_rad(-178.0), 0.0}, target, 1.7e-4, 1.36e-3, lo, hi).ok);
  EXPECT_FALSE(plan_resume({std::nan(""), 0.0}, target, 1.7e-4, 1.36e-3, lo, hi).ok);
  // At -6 deg moving towards 0 at 3 omega: no critically damped reference up to 8 wn stops
  // before -5 deg.
  EXPECT_FALSE(plan_resume({deg_to_rad(-6.0), 3e-3}, target, 1.7e-4, 1.36e-3, lo, hi).ok);
}

TEST(ControllerResume, StaysInSafeWhileNoSafeResumeExistsThenResumesWithAReference) {
  const Params p = fig6_with_period(10.0);
  const Physics ph(p);
  Controller ctl(ph, SafetyParams{}, ModeRequest::Maneuver);
  SensedInput in;
  in.has_sample = true;
  double t = 0;
  uint32_t k = 0;
  auto feed = [&](TetherState x, bool alive) {
    in.x = x;
    in.sample_time_s = t;
    in.sample_counter = k++;
    in.plant_alive = alive;
    const ControllerOutput o = ctl.step(in, 10.0);
    t += 10.0;
    return o;
  };
  // A state recorded in a campaign-like SAFE swing: -4 deg, moving towards 0 (outside the set).
  feed({deg_to_rad(-30), 0.0}, true);
  ASSERT_EQ(feed({deg_to_rad(-30), 0.0}, true).mode, Mode::Maneuver);
  ASSERT_EQ(feed({deg_to_rad(-30), 0.0}, false).mode, Mode::Safe);
  // Self-consistent samples at -4 deg, drifting slowly towards 0.
  double th = deg_to_rad(-4.0);
  for (int i = 0; i < 30; ++i) {
    const ControllerOutput o = feed({th, 1e-6}, true);
    th += 1e-5;
    EXPECT_EQ(o.mode, Mode::Safe) << i;
    EXPECT_TRUE(o.setpoint_valid);
    EXPECT_TRUE(setpoint_in_range(o.command, p.actuator.res_u_max_ohm));
  }
  EXPECT_GT(ctl.counters().resume_deferred_cycles, 0u);
  // Jumps are faults: move back into the set with consistent small steps (0.15 deg each, with a
  // consistent rate below resume_rate_max_rad_s), then the controller resumes with a reference
  // starting at the state.
  ControllerOutput o{};
  for (int i = 0; i < 200 && o.mode != Mode::Maneuver; ++i) {
    const double rate = -deg_to_rad(0.15) / 10.0;
    th += rate * 10.0;
    o = feed({th, rate}, true);
  }
  ASSERT_EQ(o.mode, Mode::Maneuver);
  EXPECT_TRUE(o.tracking_reference);
  EXPECT_NEAR(o.reference_rad, th, 1e-9) << "the reference starts at the measured state";
  EXPECT_EQ(ctl.counters().resume_plans, 2u) << "the initial entry and the resume";
  EXPECT_TRUE(setpoint_in_range(o.command, p.actuator.res_u_max_ohm));
}

TEST(ControllerResume, NewTargetDropsTheReference) {
  const Params p = fig6_with_period(10.0);
  const Physics ph(p);
  Controller ctl(ph, SafetyParams{}, ModeRequest::Maneuver);
  SensedInput in;
  in.has_sample = true;
  for (uint32_t k = 0; k < 30; ++k) {
    in.sample_counter = k;
    in.sample_time_s = 10.0 * k;
    in.x = {deg_to_rad(-40), 0.0};
    in.plant_alive = !(k >= 3 && k < 5);
    ctl.step(in, 10.0);
  }
  ASSERT_EQ(ctl.mode(), Mode::Maneuver);
  OperatorRequest r;
  r.set_target = true;
  r.target_rad = deg_to_rad(-30);
  ASSERT_EQ(ctl.request(r), RequestResult::Accepted);
  in.sample_counter = 30;
  in.sample_time_s = 300;
  const ControllerOutput o = ctl.step(in, 10.0);
  EXPECT_FALSE(o.tracking_reference);
  EXPECT_DOUBLE_EQ(o.reference_rad, deg_to_rad(-30));
}

TEST(ControllerResume, TargetOutsideTheResumeSetResumesWithPlainEq13) {
  const Params p = fig6_with_period(10.0);
  const Physics ph(p);
  SafetyParams lim;
  lim.resume_theta_max_deg = -20.0;  // the target -14.08 deg is outside
  Controller ctl(ph, lim, ModeRequest::Maneuver);
  SensedInput in;
  in.has_sample = true;
  ControllerOutput o{};
  for (uint32_t k = 0; k < 30; ++k) {
    in.sample_counter = k;
    in.sample_time_s = 10.0 * k;
    in.x = {deg_to_rad(-40), 0.0};
    in.plant_alive = !(k >= 3 && k < 5);
    o = ctl.step(in, 10.0);
  }
  EXPECT_EQ(o.mode, Mode::Maneuver);
  EXPECT_FALSE(o.tracking_reference);
  EXPECT_EQ(ctl.counters().recoveries, 1u);
  EXPECT_EQ(ctl.counters().resume_plans, 0u);
}

// The campaign's gap: Fig. 6 at a 10 s period, SAFE for 7.4 h from t = 3 h (the swing it
// leaves), then MANEUVER. Before the re-planned reference this ended tumbling.
TEST(ControllerResumeClosedLoop, LongSafeThenResumeReachesTheTargetWithoutPassingZero) {
  const Params p = fig6_with_period(10.0);
  const ResumeRun run = closed_loop_with_safe(p, 3 * 3600.0, 3 * 3600.0 + 26600.0, 40 * 3600.0);
  ASSERT_TRUE(run.resumed);
  EXPECT_TRUE(run.all_valid);
  EXPECT_EQ(run.resume_plans, 2u) << "the initial entry and the resume";
  EXPECT_EQ(run.safe_entries, 1u);
  EXPECT_EQ(run.final_mode, Mode::Maneuver);
  EXPECT_LT(run.max_theta_after_resume_rad, deg_to_rad(-5.0 + 0.5))
      << "resume state theta " << rad_to_deg(run.state_at_resume.theta_rad) << " deg, rate "
      << run.state_at_resume.rate_rad_s;
  EXPECT_GT(run.min_theta_after_resume_rad, deg_to_rad(-175.0));
  EXPECT_NEAR(rad_to_deg(run.final_theta_rad), -14.08, 0.1);
}

// Several SAFE lengths (the swing phase at the resume differs).
TEST(ControllerResumeClosedLoop, ResumesSafelyFromEveryPhaseOfTheSafeSwing) {
  const Params p = fig6_with_period(10.0);
  for (double safe_s : {3000.0, 9000.0, 15000.0, 21000.0, 26600.0, 33000.0}) {
    const ResumeRun run = closed_loop_with_safe(p, 3 * 3600.0, 3 * 3600.0 + safe_s, 40 * 3600.0);
    ASSERT_TRUE(run.resumed) << safe_s;
    EXPECT_TRUE(run.all_valid) << safe_s;
    EXPECT_EQ(run.final_mode, Mode::Maneuver) << safe_s;
    EXPECT_LT(run.max_theta_after_resume_rad, 0.0) << safe_s;
    EXPECT_NEAR(rad_to_deg(run.final_theta_rad), -14.08, 0.1) << safe_s;
  }
}

}  // namespace
}  // namespace tether::fw
