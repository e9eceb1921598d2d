// The minimum-time law after an outage longer than its maneuver, closed around the physics
// in-process (no processes), as the real-time campaign's partition-5s and freeze-plant-5s rows
// meet it at x1800: at 1000 s, in the plan's coast arc, the controller gets no sample and the
// plant no setpoint for 9000 s (5 s of wall time), so the plant holds the last setpoint while
// the tether runs on; then both come back.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "common/equilibria.hpp"
#include "firmware/controller.hpp"
#include "tests/firmware/mintime_params.hpp"

namespace tether::fw {
namespace {

using testing::mintime_params;
constexpr double kPeriodS = testing::kMinTimePeriodS;

struct OutageRun {
  double max_excursion_deg = 0.0;  // largest |theta - target| after the outage began
  double final_theta_deg = 0.0;
  double settled_at_s = -1.0;      // last time |theta - target| > 0.1 deg after the outage (+10 s)
  Mode final_mode = Mode::Boot;
  double min_res_u_ohm = 1e300, max_res_u_ohm = -1e300;  // commands sent
  std::vector<double> outage_res_u_ohm;  // the commands sent during the outage, one per period
  ControllerCounters counters{};
};

// outage [from_s, to_s): no sample to the controller, no setpoint to the plant (it holds the
// last one), the plant's heartbeat lost after heartbeat_lost_after_s of it.
OutageRun fly(const Params& p, double duration_s, double from_s, double to_s) {
  const Physics ph = truth_physics(p);
  Controller ctl(model_physics(p), SafetyParams{}, ModeRequest::Maneuver);
  const double target = deg_to_rad(p.controller.target_deg);
  const double from = deg_to_rad(-82.82);
  TetherState x{from, 0.0};
  ResistorInput u{false, equilibrium_resistance(ph, from).res_u_ohm};
  OutageRun r;
  uint32_t counter = 0;
  double t = 0.0;
  for (long k = 0; t <= duration_s; ++k) {
    const bool out = t >= from_s && t < to_s;
    SensedInput in;
    in.has_sample = !out;
    in.sample_counter = counter;
    in.sample_time_s = t;
    in.x = TetherState{wrap_angle_rad(x.theta_rad), x.rate_rad_s};  // the sensor wraps
    in.has_actuator = !out;
    in.actuator_sample_counter = static_cast<uint8_t>(counter & 0xFFu);
    in.res_applied_ohm = u.open_circuit ? 0.0 : u.res_u_ohm;
    in.open_circuit = u.open_circuit;
    in.plant_alive = !(out && t >= from_s + 3.5 * 1800.0);
    const ControllerOutput o = ctl.step(in, k == 0 ? 0.0 : kPeriodS);
    if (o.setpoint_valid && !o.command.open_circuit) {
      r.min_res_u_ohm = std::fmin(r.min_res_u_ohm, o.command.res_u_ohm);
      r.max_res_u_ohm = std::fmax(r.max_res_u_ohm, o.command.res_u_ohm);
    }
    if (out) r.outage_res_u_ohm.push_back(o.setpoint_valid ? o.command.res_u_ohm : -1.0);
    if (!out && o.setpoint_valid) u = o.command;
    if (t >= from_s) {
      const double e = std::fabs(rad_to_deg(wrap_angle_rad(x.theta_rad - target)));
      r.max_excursion_deg = std::fmax(r.max_excursion_deg, e);
      if (e > 0.1) r.settled_at_s = t + kPeriodS;
    }
    r.final_mode = o.mode;
    if (std::getenv("OUTAGE_TRACE") != nullptr && k % 25 == 0) {
      std::printf("t %6.0f theta %8.2f rate %9.2e mode %-8s res %7.1f%s faults %x hat %8.2f health %d est %d coast %d\n", t,
                  rad_to_deg(wrap_angle_rad(x.theta_rad)), x.rate_rad_s, to_string(o.mode),
                  u.res_u_ohm, u.open_circuit ? " open" : "", o.fault_flags, rad_to_deg(o.theta_hat_rad),
                  static_cast<int>(o.sensor_health), o.estimator_running, o.coasting);
    }
    x = rk4_step(ph, t, x, u, kPeriodS);
    if (!out) ++counter;
    t += kPeriodS;
  }
  r.final_theta_deg = rad_to_deg(x.theta_rad);
  r.counters = ctl.counters();
  return r;
}

TEST(ControllerMinTimeOutage, ANineThousandSecondOutageInTheCoastIsRecoveredOnTheTarget) {
  const Params p = mintime_params();
  const double from_s = 1000.0, to_s = 10000.0;
  const OutageRun r = fly(p, 80000.0, from_s, to_s);
  std::printf("outage 1000-10000 s: max excursion %.2f deg, final %.4f deg, settled (0.1 deg) at "
              "%.0f s (%.0f s after the outage), SAFE entries %llu, recoveries %llu, plans %llu, "
              "replans %llu, final mode %s\n",
              r.max_excursion_deg, r.final_theta_deg, r.settled_at_s, r.settled_at_s - to_s,
              static_cast<unsigned long long>(r.counters.safe_entries),
              static_cast<unsigned long long>(r.counters.recoveries),
              static_cast<unsigned long long>(r.counters.mintime_plans),
              static_cast<unsigned long long>(r.counters.mintime_replans), to_string(r.final_mode));
  ASSERT_GT(r.max_excursion_deg, 90.0) << "the outage must leave the tether far from any plan";
  EXPECT_EQ(r.final_mode, Mode::Maneuver);
  EXPECT_EQ(r.counters.safe_entries, 0u) << "the prediction followed the plant through the outage";
  EXPECT_GE(r.counters.mintime_plans, 2u) << "planned afresh from the estimated state";
  EXPECT_LT(r.settled_at_s - to_s, 8000.0) << "back within 0.1 deg well inside the run";
  EXPECT_NEAR(rad_to_deg(wrap_angle_rad(deg_to_rad(r.final_theta_deg))), -14.08, 0.1);
  EXPECT_GE(r.min_res_u_ohm, 0.0);
  EXPECT_LE(r.max_res_u_ohm, p.actuator.res_u_max_ohm);
  EXPECT_EQ(r.counters.guard_trips, 0u);
}

// controller.track_blind_cycles sets when the blind hold begins: a 200 s outage (20 periods) in the
// coast is shorter than the default 30 periods, so the law flies on; with 5 the law repeats its
// last command from the fifth period on, and plans afresh when the reports return.
TEST(ControllerMinTimeOutage, TheBlindHoldBeginsAfterTrackBlindCyclesPeriods) {
  Params p = mintime_params();
  ASSERT_EQ(p.controller.track_blind_cycles, 30u) << "the default";
  const double from_s = 1000.0, to_s = 1200.0;
  const OutageRun flying = fly(p, 6000.0, from_s, to_s);
  p.controller.track_blind_cycles = 5;
  const OutageRun held = fly(p, 6000.0, from_s, to_s);
  ASSERT_EQ(held.outage_res_u_ohm.size(), 20u);
  ASSERT_EQ(flying.outage_res_u_ohm.size(), 20u);
  // blind from the sample time 5 periods after the last actuator report (at from_s - period)
  for (std::size_t i = 4; i < held.outage_res_u_ohm.size(); ++i) {
    EXPECT_EQ(held.outage_res_u_ohm[i], held.outage_res_u_ohm[3]) << "period " << i << " of the outage";
  }
  EXPECT_EQ(held.counters.mintime_plans, flying.counters.mintime_plans + 1)
      << "one fresh plan when the reports return after a blind hold, none without it";
  EXPECT_EQ(held.counters.guard_trips, 0u);
  EXPECT_EQ(flying.counters.guard_trips, 0u);
}

}  // namespace
}  // namespace tether::fw
