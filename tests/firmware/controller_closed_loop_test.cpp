// The controller closed around the physics in-process (common rk4_step at 1 s, zero-order hold,
// as the rig does in lockstep): the paper's Fig. 6 maneuver, agreement with simulate_maneuver,
// HOLD = equilibrium resistance, the clamped Fig. 5 case, and the output guard under random
// inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "common/control.hpp"
#include "common/equilibria.hpp"
#include "common/simulate.hpp"
#include "firmware/controller.hpp"
#include "tests/firmware/sensed_input.hpp"

namespace tether::fw {
namespace {

constexpr double kClosedLoopInf = std::numeric_limits<double>::infinity();

double equilibrium_resistance_for_test(const Physics& ph, double theta_rad) {
  const ResistanceResult r = equilibrium_resistance(ph, theta_rad);
  EXPECT_TRUE(r.feasible) << r.reason;
  return r.res_u_ohm;
}

struct Trajectory {
  std::vector<double> t_s, theta_rad, cmd_ohm;
  double settle_s = 0;  // last time with |error| > 0.1 deg
  double min_cmd = kClosedLoopInf, max_cmd = -kClosedLoopInf;
  double saturated_s = 0;
  bool all_valid = true;
};

// Plant at rest at from_rad at t = 0 holding hold_ohm until the first setpoint; controller
// sampled exactly (no noise) every dt.
Trajectory close_loop(const Params& p, double from_rad, ModeRequest mode, double duration_s,
                      double hold_ohm) {
  const Physics ph(p);
  Controller ctl(ph, SafetyParams{}, mode);
  const double dt = p.controller.period_s;
  TetherState x{from_rad, 0.0};
  ResistorInput u{false, hold_ohm};
  Trajectory tr;
  const double target = deg_to_rad(p.controller.target_deg);
  const auto n = static_cast<long>(std::llround(duration_s / dt));
  for (long k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) * dt;
    const SensedInput in = testing::sample_at(static_cast<uint32_t>(k), t, x);
    const ControllerOutput o = ctl.step(in, dt);
    if (o.setpoint_valid) {
      if (!setpoint_in_range(o.command, p.actuator.res_u_max_ohm)) tr.all_valid = false;
      u = o.command;
      tr.min_cmd = std::fmin(tr.min_cmd, u.res_u_ohm);
      tr.max_cmd = std::fmax(tr.max_cmd, u.res_u_ohm);
    }
    if (o.saturation != Saturation::None) tr.saturated_s += dt;
    tr.t_s.push_back(t);
    tr.theta_rad.push_back(x.theta_rad);
    tr.cmd_ohm.push_back(u.res_u_ohm);
    if (std::fabs(wrap_angle_rad(x.theta_rad - target)) > deg_to_rad(0.1)) tr.settle_s = t;
    if (k < n) x = rk4_step(ph, t, x, u, dt);
  }
  return tr;
}

Params fig6() {
  Params p;
  p.controller.target_deg = -14.08;
  p.controller.wn_rad_s = 1.7e-4;
  p.controller.zeta = 1.0;
  p.controller.period_s = 1.0;
  return p;
}

TEST(ControllerClosedLoop, Fig6ReachesTargetWithin25HoursWithPositiveResistance) {
  const Params p = fig6();
  const Physics ph(p);
  const double from = deg_to_rad(-82.82);
  const double hold = equilibrium_resistance_for_test(ph, from);
  const Trajectory tr = close_loop(p, from, ModeRequest::Maneuver, 25 * 3600.0, hold);
  EXPECT_TRUE(tr.all_valid);
  EXPECT_LT(tr.settle_s, 25 * 3600.0);
  EXPECT_NEAR(tr.settle_s / 3600.0, 14.4, 0.5) << "reference: within 0.1 deg after 14.4 h";
  EXPECT_NEAR(rad_to_deg(tr.theta_rad.back()), -14.08, 0.01);
  EXPECT_GT(tr.min_cmd, 100.0) << "Res_u stays positive (reference 106.5 .. 545.4 Ohm)";
  EXPECT_LT(tr.max_cmd, 546.0);
  EXPECT_EQ(tr.saturated_s, 0.0);
}

TEST(ControllerClosedLoop, MatchesSimulateManeuverShiftedByTheStartupCycle) {
  // BOOT -> STANDBY on the first sample, MANEUVER from the second (t = 1 s); until then the
  // plant holds the equilibrium resistance of the start, so the tether rests there and the
  // controller's run is simulate_maneuver shifted by 1 s.
  const Params p = fig6();
  const Physics ph(p);
  const double from = deg_to_rad(-82.82);
  const double hold = equilibrium_resistance_for_test(ph, from);
  const double duration = 20 * 3600.0;
  const Trajectory tr = close_loop(p, from, ModeRequest::Maneuver, duration + 1.0, hold);
  std::vector<double> sim_theta;
  simulate_maneuver(
      ph, from, deg_to_rad(-14.08), ControlGains::from(1.0, 1.7e-4), duration, 1.0,
      [&sim_theta](const Sample& s) { sim_theta.push_back(s.x.theta_rad); }, 0.0);
  ASSERT_GE(sim_theta.size(), 1000u);
  ASSERT_GE(tr.theta_rad.size(), sim_theta.size() + 1);
  double worst = 0;
  for (size_t i = 0; i < sim_theta.size(); ++i) {
    worst = std::fmax(worst, std::fabs(tr.theta_rad[i + 1] - sim_theta[i]));
  }
  // The start equilibrium is exact only to the root's accuracy: the 1 s of rest differs by
  // ~1e-12 rad; the closed loop is contracting, so the runs stay together.
  EXPECT_LT(worst, 1e-7) << "max |theta_fw - theta_sim| in rad";
}

TEST(ControllerClosedLoop, HoldCommandsTheTargetEquilibriumResistance) {
  Params p = fig6();
  const Physics ph(p);
  const double target = deg_to_rad(-14.08);
  // Start at the target: HOLD keeps it there (a stable equilibrium, no drift).
  const Trajectory tr = close_loop(p, target, ModeRequest::Hold, 6 * 3600.0,
                                   equilibrium_resistance_for_test(ph, target));
  for (size_t i = 2; i < tr.cmd_ohm.size(); ++i) ASSERT_NEAR(tr.cmd_ohm[i], 545.38, 0.01);
  double drift = 0;
  for (double th : tr.theta_rad) drift = std::fmax(drift, std::fabs(th - target));
  EXPECT_LT(drift, 1e-6);
}

TEST(ControllerClosedLoop, HoldFromFarAwayIsNaturalDampingNotAManeuver) {
  // From -82.82 deg HOLD only steps Res_u to 545.38: after 25 h the tether still swings far
  // from the target (the paper: more than 360 days), unlike MANEUVER.
  const Params p = fig6();
  const Physics ph(p);
  const double from = deg_to_rad(-82.82);
  const Trajectory tr = close_loop(p, from, ModeRequest::Hold, 25 * 3600.0,
                                   equilibrium_resistance_for_test(ph, from));
  double max_err = 0;
  for (size_t i = tr.theta_rad.size() - 7200; i < tr.theta_rad.size(); ++i) {
    max_err = std::fmax(max_err, std::fabs(rad_to_deg(tr.theta_rad[i]) + 14.08));
  }
  EXPECT_GT(max_err, 5.0);
}

TEST(ControllerClosedLoop, Fig5CaseIsClampedNeverNegativeAndStillArrives) {
  // -165.93 -> -14.08: Eq. 13 asks for Res_u < 0 near -90 deg (reference: down to -1169 Ohm);
  // the controller clamps at 0 (Low) where it asks for more current than a short gives, opens
  // the circuit where it asks for a negative conductance, and still reaches -14.09 by 20 h.
  Params p = fig6();
  const Physics ph(p);
  const double from = deg_to_rad(-165.93);
  Controller ctl(ph, SafetyParams{}, ModeRequest::Maneuver);
  TetherState x{from, 0.0};
  ResistorInput u{false, equilibrium_resistance_for_test(ph, from)};
  double min_unclamped = kClosedLoopInf, min_cmd = kClosedLoopInf;
  uint64_t low = 0, open = 0;
  for (long k = 0; k <= 20 * 3600; ++k) {
    const SensedInput in = testing::sample_at(static_cast<uint32_t>(k), static_cast<double>(k), x);
    const ControllerOutput o = ctl.step(in, 1.0);
    if (o.setpoint_valid) {
      u = o.command;
      min_cmd = std::fmin(min_cmd, u.open_circuit ? kClosedLoopInf : u.res_u_ohm);
    }
    if (o.mode == Mode::Maneuver) min_unclamped = std::fmin(min_unclamped, o.res_u_unclamped_ohm);
    if (o.saturation == Saturation::Low) {
      ++low;
      EXPECT_EQ(o.command.res_u_ohm, 0.0);
    } else if (o.saturation == Saturation::OpenCircuit && o.mode == Mode::Maneuver) {
      ++open;  // a negative conductance asked for: no current
      EXPECT_TRUE(o.command.open_circuit);
    }
    x = rk4_step(ph, static_cast<double>(k), x, u, 1.0);
  }
  EXPECT_LT(min_unclamped, -500.0);
  EXPECT_GE(min_cmd, 0.0);
  EXPECT_GT(low, 0u);
  EXPECT_GT(open, 0u);
  EXPECT_GT(ctl.counters().saturated_s, 0.0);
  EXPECT_EQ(ctl.counters().saturated_cycles, low + open);
  EXPECT_NEAR(rad_to_deg(x.theta_rad), -14.09, 0.05);
}

TEST(ControllerOutputGuard, GuardPredicateRejectsEverythingOutsideTheRange) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(setpoint_in_range(ResistorInput{false, 0.0}, 100.0));
  EXPECT_TRUE(setpoint_in_range(ResistorInput{false, 100.0}, 100.0));
  EXPECT_TRUE(setpoint_in_range(ResistorInput{true, nan}, 100.0)) << "open circuit ignores res";
  for (double bad : {nan, -nan, -1e-12, 100.0000001, kClosedLoopInf, -kClosedLoopInf}) {
    EXPECT_FALSE(setpoint_in_range(ResistorInput{false, bad}, 100.0)) << bad;
  }
}

TEST(ControllerOutputGuard, RandomisedInputsNeverGiveAnInvalidSetpoint) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double specials[] = {std::numeric_limits<double>::quiet_NaN(), kClosedLoopInf, -kClosedLoopInf, 0.0,
                             -0.0, 1e300, -1e300, 1e-300, 3.14159265358979, -3.14159265358979,
                             -1.5707963267948966, 0.0014};
  auto pick = [&](double lo, double hi) {
    if (uni(rng) < 0.15) return specials[static_cast<size_t>(uni(rng) * 12) % 12];
    return lo + (hi - lo) * uni(rng);
  };
  // Both paths: the raw-sample law (estimator.enabled = 0) sees every wild sample, so each
  // saturation kind shows; with the estimator (the default) they are gated and the estimate
  // stays smooth, and the same guard holds.
  for (const uint32_t estimator : {0u, 1u})
  for (double res_max : {100.0e3, 200.0}) {  // a small range makes High saturation frequent
    Params p = fig6();
    p.estimator.enabled = estimator;
    p.actuator.res_u_max_ohm = res_max;
    p.controller.target_deg = -82.82;  // feasible for both ranges
    const Physics ph(p);
    SafetyParams lim;
    lim.recover_cycles = 2;
    lim.rate_limit_rad_s = 1e3;  // let wild rates reach the control law
    lim.jump_tol_rad = 1e3;
    Controller ctl(ph, lim, ModeRequest::Maneuver);
    uint64_t valid = 0;
    std::array<uint64_t, 4> sat{};
    double t = 0;
    for (int i = 0; i < 200000; ++i) {
      SensedInput in;
      in.has_sample = uni(rng) < 0.9;
      t += uni(rng) < 0.02 ? pick(-10, 10) : 1.0;
      in.sample_time_s = t;
      in.x.theta_rad = pick(-3.2, 3.2);
      in.x.rate_rad_s = uni(rng) < 0.5 ? pick(-1e-2, 1e-2) : pick(-1e-5, 1e-5);
      in.e2e_rejected = uni(rng) < 0.01 ? 1u : 0u;
      in.plant_alive = uni(rng) > 0.005;
      if (uni(rng) < 0.002) {
        OperatorRequest q;
        q.mode = static_cast<ModeRequest>(static_cast<uint8_t>(uni(rng) * 6));
        q.set_target = uni(rng) < 0.5;
        q.target_rad = pick(-3.2, 0.0);
        ctl.request(q);
      }
      const ControllerOutput o = ctl.step(in, uni(rng) < 0.01 ? pick(0, 5) : 1.0);
      if (!o.setpoint_valid) continue;
      ++valid;
      ++sat[static_cast<size_t>(o.saturation)];
      ASSERT_TRUE(setpoint_in_range(o.command, res_max)) << "cycle " << i;
      ASSERT_FALSE(std::isnan(o.command.res_u_ohm));
      ASSERT_GE(o.command.res_u_ohm, 0.0);
      ASSERT_LE(o.command.res_u_ohm, res_max);
    }
    EXPECT_GT(valid, 100000u);
    if (estimator != 0) {
      EXPECT_EQ(ctl.counters().guard_trips, 0u);
      continue;
    }
    EXPECT_GT(sat[static_cast<size_t>(Saturation::Low)], 0u) << res_max;
    if (res_max < 1000.0) {
      EXPECT_GT(sat[static_cast<size_t>(Saturation::High)], 0u) << res_max;
    }
    EXPECT_EQ(ctl.counters().guard_trips, 0u) << "the law's own clamping already holds";
  }
}

}  // namespace
}  // namespace tether::fw
