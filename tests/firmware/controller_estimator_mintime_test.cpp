// The controller with the estimator under the minimum-time law (controller.law = 1), closed
// around the physics in-process as the campaign's lockstep rig runs it (10 s control, sensor and
// plant steps, Fig. 6's -82.82 -> -14.08 deg, faults from 1000 s, in the plan's coast arc, to
// 4000 s): the last resort never trusts a sample the innovation gate rejects (a stuck sensor in
// FDI SAFE is not re-acquired; a healthy one after a dropout is), the coast bound follows the
// law (a 3000 s outage across the plan's brake is coasted, not SAFE), and a coast that ran ahead
// of the plant is redone from the last reading.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "common/equilibria.hpp"
#include "firmware/controller.hpp"
#include "tests/firmware/mintime_params.hpp"

namespace tether::fw {
namespace {

using testing::mintime_params;
constexpr double kPeriodS = testing::kMinTimePeriodS;
constexpr double kFaultFromS = 1000.0, kFaultToS = 4000.0;

struct MintimeRun {
  std::vector<double> theta_rad, theta_hat_rad;
  std::vector<Mode> mode;
  std::vector<SensorHealth> health;
  ControllerCounters counters{};
  double final_theta_rad = 0.0;
};

// sensor(t, truth, sensed): false = no sample this cycle. stall(t): the controller steps this
// cycle but the plant does not (no sample, the plant's clock stands still).
using Sensor = std::function<bool(double t_s, const TetherState& x, TetherState& sensed)>;
MintimeRun fly_mintime(const Params& p, double duration_s, const Sensor& sensor,
        const std::function<bool(double)>& stall = {}) {
  const Physics ph = truth_physics(p);
  Controller ctl(model_physics(p), SafetyParams{}, ModeRequest::Maneuver);
  const double from = deg_to_rad(-82.82);
  TetherState x{from, 0.0};
  ResistorInput u{false, equilibrium_resistance(ph, from).res_u_ohm};
  MintimeRun r;
  double t = 0.0;
  uint32_t counter = 0;
  for (long k = 0; t <= duration_s; ++k) {
    const double ctl_t = static_cast<double>(k) * kPeriodS;
    const bool stalled = stall && stall(ctl_t);
    SensedInput in;
    TetherState sensed = x;
    in.has_sample = !stalled && (sensor ? sensor(t, x, sensed) : true);
    in.sample_counter = counter;
    in.sample_time_s = t;
    in.x = sensed;
    in.has_actuator = !stalled;
    in.actuator_sample_counter = static_cast<uint8_t>(counter & 0xFFu);
    in.res_applied_ohm = u.open_circuit ? 0.0 : u.res_u_ohm;
    in.open_circuit = u.open_circuit;
    const ControllerOutput o = ctl.step(in, k == 0 ? 0.0 : kPeriodS);
    if (stalled) continue;  // the plant did not take this cycle's command
    if (o.setpoint_valid) u = o.command;
    r.theta_rad.push_back(x.theta_rad);
    r.theta_hat_rad.push_back(o.theta_hat_rad);
    r.mode.push_back(o.mode);
    r.health.push_back(o.sensor_health);
    x = rk4_step(ph, t, x, u, kPeriodS);
    t += kPeriodS;
    ++counter;
  }
  r.final_theta_rad = x.theta_rad;
  r.counters = ctl.counters();
  return r;
}

bool in_fault(double t) { return t >= kFaultFromS && t < kFaultToS; }

double max_dev_mintime_deg(const MintimeRun& a, const MintimeRun& b) {
  double worst = 0.0;
  for (size_t i = 0; i < std::min(a.theta_rad.size(), b.theta_rad.size()); ++i) {
    worst = std::fmax(worst, std::fabs(a.theta_rad[i] - b.theta_rad[i]));
  }
  return rad_to_deg(worst);
}

size_t index_of(double t_s) { return static_cast<size_t>(std::llround(t_s / kPeriodS)); }

// A coast bound small enough that the minimum-time coast runs out inside the fault window
// (the law's bound is then 1e-4 rad x 86.2 = 0.49 deg, passed during the plan's brake), so that
// the rule for FDI SAFE is what the run tests.
Params short_coast() {
  Params p = mintime_params();
  p.estimator.fdi_coast_sigma_theta_rad = 1e-4;
  return p;
}

TEST(ControllerEstimatorMinTime, AStuckSensorIsNotTrustedWhenTheCoastRunsOutItStaysSafe) {
  const Params p = short_coast();
  const double stuck = deg_to_rad(-60.0);
  const MintimeRun r = fly_mintime(p, 8000.0, [&](double t, const TetherState&, TetherState& s) {
    if (in_fault(t)) s = TetherState{stuck, 0.0};
    return true;
  });
  ASSERT_GE(r.counters.fdi_safe_entries, 1u) << "the test needs the coast to run out";
  EXPECT_EQ(r.counters.estimator_restarts, 0u) << "never restarted from the stuck sample";
  double worst_hat = 0.0;
  for (size_t i = index_of(kFaultFromS); i < index_of(kFaultToS); ++i) {
    worst_hat = std::fmax(worst_hat, std::fabs(wrap_angle_rad(r.theta_hat_rad[i] - r.theta_rad[i])));
    ASSERT_NE(r.health[i], SensorHealth::Trusted) << "stuck sample trusted at " << static_cast<double>(i) * kPeriodS << " s";
  }
  std::printf("stuck -60 deg, coast bound 1e-4 rad: SAFE entries %llu, estimate within %.4f deg of "
              "the truth during the fault\n",
              static_cast<unsigned long long>(r.counters.fdi_safe_entries), rad_to_deg(worst_hat));
  EXPECT_LT(rad_to_deg(worst_hat), 0.1) << "the estimate stays on the prediction, not on -60 deg";
  const size_t safe_at = [&] {
    for (size_t i = index_of(kFaultFromS); i < r.mode.size(); ++i) {
      if (r.mode[i] == Mode::Safe) return i;
    }
    return r.mode.size();
  }();
  for (size_t i = safe_at; i < index_of(kFaultToS); ++i) {
    ASSERT_EQ(r.mode[i], Mode::Safe) << "stays in SAFE while the sensor is stuck, at " << static_cast<double>(i) * kPeriodS;
  }
  EXPECT_EQ(r.mode.back(), Mode::Maneuver) << "recovers once the sensor is healthy again";
  EXPECT_NEAR(rad_to_deg(r.final_theta_rad), -14.08, 0.1);
}

TEST(ControllerEstimatorMinTime, AHealthySensorAfterADropoutIntoSafeIsTrustedAgain) {
  const Params p = short_coast();
  const MintimeRun r = fly_mintime(p, 8000.0, [](double t, const TetherState&, TetherState&) { return !in_fault(t); });
  ASSERT_GE(r.counters.fdi_safe_entries, 1u) << "the test needs the coast to run out";
  EXPECT_EQ(r.counters.estimator_restarts, 0u);
  const size_t back = index_of(kFaultToS);
  size_t trusted_at = r.health.size();
  for (size_t i = back; i < r.health.size(); ++i) {
    if (r.health[i] == SensorHealth::Trusted) {
      trusted_at = i;
      break;
    }
  }
  ASSERT_LT(trusted_at, r.health.size()) << "never trusted again";
  EXPECT_LE(trusted_at - back, static_cast<size_t>(p.estimator.fdi_recover_samples + 1))
      << "trusted after the recovery count";
  EXPECT_EQ(r.mode.back(), Mode::Maneuver);
  EXPECT_NEAR(rad_to_deg(r.final_theta_rad), -14.08, 0.1);
}

TEST(ControllerEstimatorMinTime, AThreeThousandSecondOutageAcrossTheBrakeIsCoastedNotSafe) {
  // Default tuning: Eq. 13's bound 0.05 deg x A(Eq. 13) / A(tracker) = 0.05 x 86.2 / 1 = 4.3 deg.
  // With Eq. 13's bound the coast ran out 80 s into the brake (sigma 0.058 deg; SAFE, 10.8 deg).
  const Params p = mintime_params();
  const MintimeRun clean = fly_mintime(p, 8000.0, {});
  for (const char* kind : {"dropout", "stuck", "bias 10 deg"}) {
    const std::string k = kind;
    const MintimeRun r = fly_mintime(p, 8000.0, [&](double t, const TetherState& x, TetherState& s) {
      if (!in_fault(t)) return true;
      if (k == "dropout") return false;
      if (k == "stuck") s = TetherState{deg_to_rad(-60.0), 0.0};
      if (k == "bias 10 deg") s.theta_rad = x.theta_rad + deg_to_rad(10.0);
      return true;
    });
    const double dev = max_dev_mintime_deg(r, clean);
    std::printf("min-time, %s 1000-4000 s: coasted %.0f s, SAFE entries %llu, max deviation %.4f deg\n",
                kind, r.counters.coast_s, static_cast<unsigned long long>(r.counters.safe_entries), dev);
    EXPECT_EQ(r.counters.safe_entries, 0u) << kind;
    EXPECT_GE(r.counters.coast_s, 2900.0) << kind;
    EXPECT_LT(dev, 1.0) << kind;
    EXPECT_EQ(r.counters.estimator_restarts, 0u) << kind;
  }
}

TEST(ControllerEstimatorMinTime, ACoastThatRanAheadOfThePlantIsRedoneFromTheLastReading) {
  // Three controller cycles at 1100-1120 s with no sample while the plant's clock stands still
  // (as a lockstep rig whose plant answered forged frames does): the prediction runs 30 s ahead.
  const Params p = mintime_params();
  const MintimeRun clean = fly_mintime(p, 8000.0, {});
  const MintimeRun r = fly_mintime(p, 8000.0, {}, [](double t) { return t >= 1100.0 && t < 1130.0; });
  EXPECT_GE(r.counters.estimator_rewinds, 1u);
  double worst_hat = 0.0;
  for (size_t i = 0; i < r.theta_rad.size(); ++i) {
    worst_hat = std::fmax(worst_hat, std::fabs(wrap_angle_rad(r.theta_hat_rad[i] - r.theta_rad[i])));
  }
  const double dev = max_dev_mintime_deg(r, clean);
  std::printf("coast 30 s ahead of the plant: rewinds %llu, estimate within %.5f deg of the truth, "
              "max deviation %.4f deg\n",
              static_cast<unsigned long long>(r.counters.estimator_rewinds), rad_to_deg(worst_hat), dev);
  EXPECT_LT(rad_to_deg(worst_hat), 0.01);
  EXPECT_LT(dev, 0.1);
  EXPECT_EQ(r.counters.safe_entries, 0u);
}

// The coast bound while a plan flies is fdi_coast_sigma_theta_rad x A(wn) / A(track_wn), with
// A(wn) = max(1, |d theta2ddot / d theta2| / wn^2) at rest at the target with its equilibrium
// resistance; the amplifications are computed when the target or gains change, so a new target
// in MANEUVER gives the new target's bound (computed here independently) from its first cycle.
double amplification(const Physics& ph, double target_rad, double wn_rad_s) {
  const ResistorInput u{false, equilibrium_resistance(ph, target_rad).res_u_ohm};
  const double h = 1e-6;
  const double k = std::fabs(ph.derivatives(0.0, TetherState{target_rad + h, 0.0}, u).rate_rad_s -
                             ph.derivatives(0.0, TetherState{target_rad - h, 0.0}, u).rate_rad_s) /
                   (2.0 * h);
  return std::max(1.0, k / (wn_rad_s * wn_rad_s));
}

TEST(ControllerEstimatorMintime, TheCoastBoundFollowsANewTargetAndGainsFromTheirFirstCycle) {
  const Params p = mintime_params();
  const Physics model = model_physics(p);
  Controller ctl(model, SafetyParams{}, ModeRequest::Maneuver);
  const double bound = p.estimator.fdi_coast_sigma_theta_rad;
  EXPECT_EQ(ctl.coast_bound_rad(), bound) << "no plan yet";
  TetherState x{deg_to_rad(-82.82), 0.0};
  ResistorInput u{false, equilibrium_resistance(model, x.theta_rad).res_u_ohm};
  uint32_t counter = 0;
  auto cycle = [&](double dt) {
    SensedInput in;
    in.has_sample = true;
    in.sample_counter = counter;
    in.sample_time_s = counter * kPeriodS;
    in.x = x;
    in.has_actuator = true;
    in.actuator_sample_counter = static_cast<uint8_t>(counter & 0xFFu);
    in.res_applied_ohm = u.open_circuit ? 0.0 : u.res_u_ohm;
    in.open_circuit = u.open_circuit;
    const ControllerOutput o = ctl.step(in, dt);
    if (o.setpoint_valid) u = o.command;
    x = rk4_step(model, in.sample_time_s, x, u, kPeriodS);
    ++counter;
  };
  // The plan is computed in slices over a few cycles.
  cycle(0.0);
  for (int k = 0; k < 50 && !ctl.mintime().has_plan(); ++k) cycle(kPeriodS);
  ASSERT_EQ(ctl.mode(), Mode::Maneuver);
  ASSERT_TRUE(ctl.mintime().has_plan());
  const auto expected = [&](double target_rad, double wn) {
    return bound * amplification(model, target_rad, wn) /
           amplification(model, target_rad, p.controller.track_wn_rad_s);
  };
  const double b1 = ctl.coast_bound_rad();
  EXPECT_NEAR(b1, expected(deg_to_rad(-14.08), p.controller.wn_rad_s), 1e-9 * b1);
  OperatorRequest r;
  r.set_target = true;
  r.target_rad = deg_to_rad(-30.0);
  ASSERT_EQ(ctl.request(r), RequestResult::Accepted);
  cycle(kPeriodS);
  for (int k = 0; k < 50 && !ctl.mintime().has_plan(); ++k) cycle(kPeriodS);
  ASSERT_TRUE(ctl.mintime().has_plan());
  const double b2 = ctl.coast_bound_rad();
  EXPECT_NEAR(b2, expected(deg_to_rad(-30.0), p.controller.wn_rad_s), 1e-9 * b2);
  EXPECT_GT(std::fabs(b2 - b1), 0.01 * b1) << "the bound changed with the target";
  OperatorRequest g;
  g.set_gains = true;
  g.wn_rad_s = 1.0e-4;
  g.zeta = 1.0;
  ASSERT_EQ(ctl.request(g), RequestResult::Accepted);
  cycle(kPeriodS);
  ASSERT_TRUE(ctl.mintime().has_plan()) << "new gains keep the tracker's plan";
  const double b3 = ctl.coast_bound_rad();
  EXPECT_NEAR(b3, expected(deg_to_rad(-30.0), 1.0e-4), 1e-9 * b3);
  EXPECT_GT(b3, 2.0 * b2) << "A(wn) ~ 1 / wn^2";
}

}  // namespace
}  // namespace tether::fw
