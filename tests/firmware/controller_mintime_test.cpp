// The minimum-time law in the controller, closed around the physics in-process (RK4 at 1 s,
// zero-order hold, as the rig does in lockstep): the issue's three maneuvers, the default law,
// re-planning after SAFE, switching the law by request.
#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <memory>
#include <utility>

#include "common/equilibria.hpp"
#include "firmware/controller.hpp"

namespace tether::fw {
namespace {

struct LoopRun {
  double settle_s = 0.0;
  double final_theta_rad = 0.0;
  double min_cmd = 1e30, max_cmd = -1e30;
  double saturated_s = 0.0;
  bool all_valid = true;
  bool law_reported = true;  // every output carried the controller's law
  Mode final_mode = Mode::Boot;
};

Params params_for(double to_deg, Law law) {
  Params p;
  p.controller.target_deg = to_deg;
  p.controller.period_s = 1.0;
  p.controller.law = static_cast<uint32_t>(law);
  return p;
}

// Plant at rest at from_deg holding the start equilibrium's resistance until the first setpoint.
// drop_from_s..drop_to_s: no sensor samples (stale -> SAFE).
LoopRun close_mintime_loop(Controller& ctl, const Params& p, double from_deg, double duration_s,
               double drop_from_s = -1.0, double drop_to_s = -1.0) {
  const Physics ph = model_physics(p);
  const ResistanceResult r0 = equilibrium_resistance(ph, deg_to_rad(from_deg));
  TetherState x{deg_to_rad(from_deg), 0.0};
  ResistorInput u{false, r0.feasible ? r0.res_u_ohm : 545.0};
  const double target = deg_to_rad(p.controller.target_deg);
  LoopRun run;
  const auto n = static_cast<long>(duration_s);
  for (long k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k);
    SensedInput in;
    in.has_sample = !(t >= drop_from_s && t < drop_to_s);
    in.sample_counter = static_cast<uint32_t>(k);
    in.sample_time_s = t;
    in.x = x;
    const ControllerOutput o = ctl.step(in, 1.0);
    if (o.law != ctl.law()) run.law_reported = false;
    if (o.setpoint_valid) {
      if (!setpoint_in_range(o.command, p.actuator.res_u_max_ohm)) run.all_valid = false;
      u = o.command;
      if (o.mode == Mode::Maneuver) {
        run.min_cmd = std::fmin(run.min_cmd, u.res_u_ohm);
        run.max_cmd = std::fmax(run.max_cmd, u.res_u_ohm);
      }
    }
    if (o.saturation != Saturation::None) run.saturated_s += 1.0;
    if (std::fabs(wrap_angle_rad(x.theta_rad - target)) > deg_to_rad(0.1)) run.settle_s = t;
    run.final_mode = o.mode;
    if (k < n) x = rk4_step(ph, t, x, u, 1.0);
  }
  run.final_theta_rad = x.theta_rad;
  return run;
}

TEST(ControllerMinTime, MeetsTheIssueTimesWithinTheResistorRange) {
  struct Case {
    double from_deg, to_deg, limit_h;
  };
  for (const Case c : {Case{-82.82, -14.08, 1.0}, Case{-176.0, -100.0, 1.0},
                       Case{-165.93, -14.08, 2.0}}) {
    const Params p = params_for(c.to_deg, Law::MinTime);
    auto ctl = std::make_unique<Controller>(model_physics(p), SafetyParams{}, ModeRequest::Maneuver);
    ASSERT_EQ(ctl->law(), Law::MinTime);
    const LoopRun r = close_mintime_loop(*ctl, p, c.from_deg, 3.0 * 3600.0);
    EXPECT_LE(r.settle_s / 3600.0, c.limit_h) << c.from_deg;
    EXPECT_NEAR(r.final_theta_rad, deg_to_rad(c.to_deg), deg_to_rad(0.01)) << c.from_deg;
    EXPECT_EQ(r.saturated_s, 0.0) << c.from_deg;
    EXPECT_TRUE(r.all_valid);
    EXPECT_TRUE(r.law_reported);
    EXPECT_GE(r.min_cmd, 0.0);
    EXPECT_LE(r.max_cmd, p.actuator.res_u_max_ohm);
    EXPECT_EQ(ctl->counters().mintime_plans, 1u) << c.from_deg;
    EXPECT_EQ(ctl->counters().mintime_plan_failures, 0u);
    EXPECT_EQ(r.final_mode, Mode::Maneuver);
  }
}

TEST(ControllerMinTime, PlanningIsSlicedOverCyclesHoldingTheStart) {
  // No cycle computes a whole plan: the first plan takes kPlanSlices cycles, one slice each,
  // during which the start's equilibrium resistance holds the tether at rest.
  const Params p = params_for(-14.08, Law::MinTime);
  const Physics ph = model_physics(p);
  auto ctl = std::make_unique<Controller>(ph, SafetyParams{}, ModeRequest::Maneuver);
  const ResistanceResult r0 = equilibrium_resistance(ph, deg_to_rad(-82.82));
  const TetherState x{deg_to_rad(-82.82), 0.0};
  int maneuver_cycles = 0;
  for (int k = 0; k < 20 && !ctl->mintime().has_plan(); ++k) {
    SensedInput in;
    in.has_sample = true;
    in.sample_counter = static_cast<uint32_t>(k);
    in.sample_time_s = k;
    in.x = x;
    const uint64_t slices = ctl->mintime().slices();
    const ControllerOutput o = ctl->step(in, 1.0);
    if (o.mode != Mode::Maneuver) continue;
    ++maneuver_cycles;
    EXPECT_LE(ctl->mintime().slices() - slices, 1u);
    if (!ctl->mintime().has_plan()) {
      ASSERT_TRUE(o.setpoint_valid);
      EXPECT_NEAR(o.command.res_u_ohm, r0.res_u_ohm, 1e-9);
    }
  }
  EXPECT_TRUE(ctl->mintime().has_plan());
  EXPECT_EQ(maneuver_cycles, kPlanSlices);
  EXPECT_EQ(ctl->counters().mintime_plans, 1u);
}

// The rig in real time, in-process: a sample every period_s, each setpoint reaching the plant
// latency_s after its sample (applied from the next 1 s plant step, held until the next one),
// and the node telling the controller the plant's clock at the send (SensedInput::plant_time_s)
// and the resistance applied at each sample (the PlantActuator report).
LoopRun close_loop_rt(Controller& ctl, const Params& p, double from_deg, double duration_s,
                      double period_s, double latency_s) {
  const Physics ph = model_physics(p);
  const ResistanceResult r0 = equilibrium_resistance(ph, deg_to_rad(from_deg));
  TetherState x{deg_to_rad(from_deg), 0.0};
  ResistorInput applied{false, r0.res_u_ohm};
  std::deque<std::pair<long, ResistorInput>> pending;  // (step where it applies, setpoint)
  const double target = deg_to_rad(p.controller.target_deg);
  const auto every = static_cast<long>(period_s);
  const auto delay = static_cast<long>(std::ceil(latency_s));
  LoopRun run;
  const auto n = static_cast<long>(duration_s);
  for (long k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k);
    if (k % every == 0) {
      SensedInput in;
      in.has_sample = true;
      in.sample_counter = static_cast<uint32_t>(k / every);
      in.sample_time_s = t;
      in.x = x;
      in.has_plant_time = true;
      in.plant_time_s = t + latency_s;
      // What tether-fw gives the estimator in real time: the plant's report of the resistance
      // applied at this sample, and the flag that the command's application time is unknown.
      in.command_timing_unknown = true;
      in.has_actuator = true;
      in.actuator_sample_counter = static_cast<uint8_t>((k / every) & 0xFF);
      in.open_circuit = applied.open_circuit;
      in.res_applied_ohm = applied.open_circuit ? 0.0 : applied.res_u_ohm;
      const ControllerOutput o = ctl.step(in, period_s);
      if (o.setpoint_valid) {
        if (!setpoint_in_range(o.command, p.actuator.res_u_max_ohm)) run.all_valid = false;
        pending.emplace_back(k + delay, o.command);
      }
      if (o.saturation != Saturation::None) run.saturated_s += period_s;
      run.final_mode = o.mode;
    }
    while (!pending.empty() && k >= pending.front().first) {
      applied = pending.front().second;
      pending.pop_front();
    }
    if (std::fabs(wrap_angle_rad(x.theta_rad - target)) > deg_to_rad(0.1)) run.settle_s = t;
    if (k < n) x = rk4_step(ph, t, x, applied, 1.0);
  }
  run.final_theta_rad = x.theta_rad;
  return run;
}

TEST(ControllerMinTime, RealTimeLatencyAndHoldStayWithinTenPercentOfLockstep) {
  // At x1800 the rig runs a 10 s period and a setpoint reaches the plant a fraction of a
  // period after its sample. Compensated (controller.track_hold_comp = 1, the default) every
  // maneuver settles within 10 % of the 1 s lockstep loop and never saturates; the law of the
  // sample instant (0) saturates and, on the maneuvers that switch mid-way, is more than 10 %
  // slower at a latency of 7 s (as the rig measured before the compensation).
  struct Case {
    double from_deg, to_deg;
    bool uncompensated_slow;
  };
  for (const Case c : {Case{-82.82, -14.08, true}, Case{-176.0, -100.0, false},
                       Case{-165.93, -14.08, true}}) {
    Params lock = params_for(c.to_deg, Law::MinTime);
    auto ref_ctl = std::make_unique<Controller>(model_physics(lock), SafetyParams{}, ModeRequest::Maneuver);
    const LoopRun ref = close_mintime_loop(*ref_ctl, lock, c.from_deg, 3.0 * 3600.0);
    // Neither the law on the raw samples (estimator.enabled = 0) nor the law on the estimate
    // (the default) saturates.
    for (const uint32_t est : {0u, 1u}) for (const double lat : {2.0, 7.0, 9.5}) {
      Params rt = lock;
      rt.controller.period_s = 10.0;
      rt.estimator.enabled = est;
      auto ctl = std::make_unique<Controller>(model_physics(rt), SafetyParams{}, ModeRequest::Maneuver);
      const LoopRun r = close_loop_rt(*ctl, rt, c.from_deg, 3.0 * 3600.0, 10.0, lat);
      EXPECT_LE(r.settle_s, 1.1 * ref.settle_s) << c.from_deg << " latency " << lat << " est " << est;
      EXPECT_EQ(r.saturated_s, 0.0) << c.from_deg << " latency " << lat << " est " << est;
      EXPECT_NEAR(r.final_theta_rad, deg_to_rad(c.to_deg), deg_to_rad(0.01)) << c.from_deg;
      EXPECT_TRUE(r.all_valid);
      EXPECT_EQ(ctl->counters().mintime_plans, 1u) << c.from_deg;
      EXPECT_EQ(r.final_mode, Mode::Maneuver);
    }
    // The angle-error filter (controller.track_error_filter_s) was added because with the
    // switch taken at mid-interval the estimate's angle swung by up to 0.16 deg from cycle to
    // cycle after the first switch (its bias state took up the unknown switch instant) and the
    // law without the filter saturated on -82.82 deg at a latency of 2 s. With the switch's
    // instant known (the command's departure in the plant's clock, Controller command_switch)
    // the estimate no longer swings: the unfiltered law does not saturate either.
    if (c.from_deg == -82.82) {
      Params raw_err = lock;
      raw_err.controller.period_s = 10.0;
      raw_err.controller.track_error_filter_s = 0.0;
      auto uf = std::make_unique<Controller>(model_physics(raw_err), SafetyParams{}, ModeRequest::Maneuver);
      EXPECT_EQ(close_loop_rt(*uf, raw_err, c.from_deg, 3.0 * 3600.0, 10.0, 2.0).saturated_s, 0.0);
      EXPECT_GT(uf->counters().switch_times_known, 0u);
    }
    Params off = lock;
    off.controller.period_s = 10.0;
    off.controller.track_hold_comp = 0;
    auto ctl = std::make_unique<Controller>(model_physics(off), SafetyParams{}, ModeRequest::Maneuver);
    const LoopRun r = close_loop_rt(*ctl, off, c.from_deg, 3.0 * 3600.0, 10.0, 7.0);
    EXPECT_GT(r.saturated_s, 0.0) << c.from_deg;
    if (c.uncompensated_slow) {
      EXPECT_GT(r.settle_s, 1.1 * ref.settle_s) << c.from_deg;
    }
  }
}

TEST(ControllerMinTime, Eq13StaysTheDefault) {
  const Params p;
  EXPECT_EQ(p.controller.law, 0u);
  Controller ctl(model_physics(p), SafetyParams{}, ModeRequest::Maneuver);
  EXPECT_EQ(ctl.law(), Law::Eq13);
  const LoopRun r = close_mintime_loop(ctl, p, -82.82, 3600.0);
  EXPECT_TRUE(r.law_reported);
  EXPECT_EQ(ctl.counters().mintime_plans, 0u);
  // Eq. 13 with wn = 1.7e-4 is far from the target after an hour (it takes 14.5 h).
  EXPECT_GT(std::fabs(r.final_theta_rad - deg_to_rad(-14.08)), deg_to_rad(10.0));
}

TEST(ControllerMinTime, RePlansFromTheMeasuredStateAfterSafe) {
  Params p = params_for(-14.08, Law::MinTime);
  p.estimator.enabled = 0;  // the raw-sample path: the lost sensor sends to SAFE
  auto ctl = std::make_unique<Controller>(model_physics(p), SafetyParams{}, ModeRequest::Maneuver);
  // Sensor lost from 900 s to 960 s of the 0.63 h coast: stale -> SAFE; back in MANEUVER through
  // the gate, with a new plan from wherever the tether is then.
  const LoopRun r = close_mintime_loop(*ctl, p, -82.82, 4.0 * 3600.0, 900.0, 960.0);
  EXPECT_GE(ctl->counters().safe_entries, 1u);
  EXPECT_GE(ctl->counters().recoveries, 1u);
  EXPECT_GE(ctl->counters().mintime_plans, 2u);
  EXPECT_EQ(r.final_mode, Mode::Maneuver);
  EXPECT_NEAR(r.final_theta_rad, deg_to_rad(-14.08), deg_to_rad(0.1));
  EXPECT_TRUE(r.all_valid);
  EXPECT_DOUBLE_EQ(ctl->mintime().plan().target_rad, deg_to_rad(-14.08));
  EXPECT_GT(ctl->mintime().plan().t0_s, 900.0);
}

TEST(ControllerMinTime, LawChosenByRequestPerManeuver) {
  const Params p = params_for(-14.08, Law::Eq13);
  auto ctl = std::make_unique<Controller>(model_physics(p), SafetyParams{}, ModeRequest::Hold);
  close_mintime_loop(*ctl, p, -82.82, 10.0);
  ASSERT_EQ(ctl->mode(), Mode::Hold);
  OperatorRequest rq;
  rq.mode = ModeRequest::Maneuver;
  rq.set_law = true;
  rq.law = Law::MinTime;
  ASSERT_EQ(ctl->request(rq), RequestResult::Accepted);
  EXPECT_EQ(ctl->law(), Law::MinTime);
  OperatorRequest bad;
  bad.set_law = true;
  bad.law = static_cast<Law>(7);
  EXPECT_EQ(ctl->request(bad), RequestResult::BadMode);
  EXPECT_EQ(ctl->law(), Law::MinTime);
  OperatorRequest law_only;
  law_only.set_law = true;
  law_only.law = Law::MinTime;
  EXPECT_EQ(ctl->request(law_only), RequestResult::Accepted);  // not an empty request
}

TEST(ControllerMinTime, LawNames) {
  Law l = Law::Eq13;
  EXPECT_TRUE(parse_law("mintime", l));
  EXPECT_EQ(l, Law::MinTime);
  EXPECT_STREQ(to_string(l), "mintime");
  EXPECT_TRUE(parse_law("eq13", l));
  EXPECT_STREQ(to_string(l), "eq13");
  EXPECT_FALSE(parse_law("pid", l));
  EXPECT_FALSE(parse_law(nullptr, l));
}

}  // namespace
}  // namespace tether::fw
