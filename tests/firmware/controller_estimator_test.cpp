// The controller with estimator.enabled = 1, closed around the physics in-process (common rk4_step,
// zero-order hold, as the rig does in lockstep): the paper's Figs. 5-7 on the estimate agree
// with the raw-sample controller; sensor faults mid-maneuver (10000 s to 13000 s, as in the
// fault campaign) are coasted through on the prediction in MANEUVER instead of SAFE; a bias
// present from the start is estimated; coasting ends in SAFE (damped on the estimate) once
// sigma(theta2) passes the bound; the estimate never jumps on recovery.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <optional>
#include <vector>

#include "common/equilibria.hpp"
#include "firmware/controller.hpp"
#include "tests/firmware/sensed_input.hpp"
#include "plant/plant.hpp"

namespace tether::fw {
namespace {

struct LoopRun {
  std::vector<double> t_s, theta_rad, theta_hat_rad;
  std::vector<Mode> mode;
  std::vector<bool> coasting;
  double settle_s = 0.0;
  double min_cmd = std::numeric_limits<double>::infinity(), max_cmd = 0.0;
  double saturated_s = 0.0;
  double max_hat_step_rad = 0.0;  // largest change of the estimate between two cycles beyond
                                  // what its rate explains
  bool all_valid = true;
  ControllerOutput last{};
  ControllerCounters counters{};
};

// What the sensor reports at t for the true state x (return false: no sample this cycle).
using Sensor = std::function<bool(double t_s, const TetherState& x, TetherState& sensed)>;

LoopRun close_loop(const Params& p, double from_deg, double duration_s, const Sensor& sensor) {
  const Physics ph = truth_physics(p);
  Controller ctl(model_physics(p), SafetyParams{}, ModeRequest::Maneuver);
  const double dt = p.controller.period_s;
  const double from = deg_to_rad(from_deg);
  TetherState x{from, 0.0};
  ResistorInput u{false, equilibrium_resistance(ph, from).res_u_ohm};
  const double target = deg_to_rad(p.controller.target_deg);
  LoopRun r;
  double prev_hat = std::numeric_limits<double>::quiet_NaN(), prev_rate = 0.0;
  const auto n = static_cast<long>(std::llround(duration_s / dt));
  for (long k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) * dt;
    TetherState sensed = x;
    const bool has = sensor ? sensor(t, x, sensed) : true;
    SensedInput in = testing::sample_at(static_cast<uint32_t>(k), t, sensed, has);
    testing::report_applied(in, u);
    const ControllerOutput o = ctl.step(in, k == 0 ? 0.0 : dt);
    if (o.setpoint_valid) {
      if (!setpoint_in_range(o.command, p.actuator.res_u_max_ohm)) r.all_valid = false;
      u = o.command;
      if (!u.open_circuit) {
        r.min_cmd = std::fmin(r.min_cmd, u.res_u_ohm);
        r.max_cmd = std::fmax(r.max_cmd, u.res_u_ohm);
      }
    }
    if (o.saturation != Saturation::None) r.saturated_s += dt;
    if (o.estimator_running && std::isfinite(prev_hat)) {
      const double step = std::fabs(wrap_angle_rad(o.theta_hat_rad - prev_hat - prev_rate * dt));
      r.max_hat_step_rad = std::fmax(r.max_hat_step_rad, step);
    }
    if (o.estimator_running) {
      prev_hat = o.theta_hat_rad;
      prev_rate = o.rate_hat_rad_s;
    }
    r.t_s.push_back(t);
    r.theta_rad.push_back(x.theta_rad);
    r.theta_hat_rad.push_back(o.theta_hat_rad);
    r.mode.push_back(o.mode);
    r.coasting.push_back(o.coasting);
    if (std::fabs(wrap_angle_rad(x.theta_rad - target)) > deg_to_rad(0.1)) r.settle_s = t;
    r.last = o;
    if (k < n) {
      for (int s = 0; s < static_cast<int>(std::llround(dt / p.plant.step_s)); ++s) {
        x = rk4_step(ph, t + s * p.plant.step_s, x, u, p.plant.step_s);
      }
    }
  }
  r.counters = ctl.counters();
  return r;
}

// The coast bound these runs use, the table's default (common/params.hpp says why): 0.05 deg,
// because Eq. 13 turns an estimate error d into ~80 d of steady offset near -14 deg; measured
// below, on the Fig. 6 path at 10 s cycles it coasts 9.2 h of a dropout, then SAFE.
constexpr double kCoastBoundRad = 8.7e-4;
static_assert(kCoastBoundRad == EstimatorParams{}.fdi_coast_sigma_theta_rad);

Params maneuver(double target_deg, double wn, double period_s, bool estimator) {
  Params p;
  p.controller.target_deg = target_deg;
  p.controller.wn_rad_s = wn;
  p.controller.zeta = 1.0;
  p.controller.period_s = period_s;
  p.estimator.enabled = estimator ? 1 : 0;
  p.estimator.fdi_coast_sigma_theta_rad = kCoastBoundRad;
  return p;
}

double max_dev_deg(const LoopRun& a, const LoopRun& b, double from_s) {
  double worst = 0.0;
  for (size_t i = 0; i < std::min(a.t_s.size(), b.t_s.size()); ++i) {
    if (a.t_s[i] < from_s) continue;
    worst = std::fmax(worst, std::fabs(wrap_angle_rad(a.theta_rad[i] - b.theta_rad[i])));
  }
  return rad_to_deg(worst);
}

// Real-time timing, in-process: the rig's real-time run differs from lockstep in (a) the command
// reaching the plant a fraction of a period late (the plant applies it on receipt) and (b) cycles
// that slip: the controller misses a period, the truth moves on, and the loop hands the missed
// periods to the next step() (dt = (1 + missed) periods). slip_late: the slip is only noticed one
// cycle later (RateLoop counts missed periods after the cycle that ran late), so the cycle that
// sees the late sample is given the nominal dt and the next one the missed periods.
struct Timing {
  double cmd_delay_frac = 0.0;
  int slip_every = 0;     // 0: never
  bool slip_late = false;
};

LoopRun close_loop_rt(const Params& p, double from_deg, double duration_s, const Sensor& sensor,
                      const Timing& tm) {
  const Physics ph = truth_physics(p);
  Controller ctl(model_physics(p), SafetyParams{}, ModeRequest::Maneuver);
  const double dt = p.controller.period_s;
  TetherState x{deg_to_rad(from_deg), 0.0};
  ResistorInput u{false, equilibrium_resistance(ph, x.theta_rad).res_u_ohm};
  LoopRun r;
  double t = 0.0;
  double owed = 0.0;  // missed time not yet handed to the controller (slip_late)
  double last_t = 0.0;
  long k = 0;
  auto advance = [&](double from, double span, const ResistorInput& a, const ResistorInput& b) {
    const double t_switch = from + tm.cmd_delay_frac * dt;
    double tt = from;
    while (tt < from + span - 1e-9) {
      const double h = std::min(p.plant.step_s, from + span - tt);
      x = rk4_step(ph, tt, x, tt < t_switch ? a : b, h);
      tt += h;
    }
  };
  while (t <= duration_s) {
    TetherState sensed = x;
    const bool has = sensor ? sensor(t, x, sensed) : true;
    SensedInput in = testing::sample_at(static_cast<uint32_t>(k), t, sensed, has);
    testing::report_applied(in, u);
    double dt_ctl = k == 0 ? 0.0 : t - last_t;
    if (tm.slip_late && k > 0) {
      const double real = dt_ctl;
      dt_ctl = std::min(real, dt) + owed;
      owed = real - std::min(real, dt);
    }
    last_t = t;
    const ControllerOutput o = ctl.step(in, dt_ctl);
    const ResistorInput before = u;
    if (o.setpoint_valid) u = o.command;
    r.t_s.push_back(t);
    r.theta_rad.push_back(x.theta_rad);
    r.theta_hat_rad.push_back(o.theta_hat_rad);
    r.mode.push_back(o.mode);
    r.coasting.push_back(o.coasting);
    r.last = o;
    ++k;
    const bool slip = tm.slip_every > 0 && k % tm.slip_every == 0;
    const double span = slip ? 2.0 * dt : dt;
    advance(t, span, before, u);
    t += span;
  }
  r.counters = ctl.counters();
  return r;
}

double max_dev_time_deg(const LoopRun& a, const LoopRun& b, double from_s) {
  // b sampled at a's times (nearest earlier sample of b: both start at 0 on a 10 s grid)
  double worst = 0.0;
  size_t j = 0;
  for (size_t i = 0; i < a.t_s.size(); ++i) {
    if (a.t_s[i] < from_s) continue;
    while (j + 1 < b.t_s.size() && b.t_s[j + 1] <= a.t_s[i] + 1e-9) ++j;
    if (std::fabs(b.t_s[j] - a.t_s[i]) > 1e-6) continue;
    worst = std::fmax(worst, std::fabs(wrap_angle_rad(a.theta_rad[i] - b.theta_rad[j])));
  }
  return rad_to_deg(worst);
}

struct Paper {
  const char* name;
  double from_deg, to_deg, wn;
};

class EstimatorPaperManeuvers : public ::testing::TestWithParam<Paper> {};

TEST_P(EstimatorPaperManeuvers, OnTheEstimateTheyMatchTheRawSampleControllerAndThePaper) {
  const Paper c = GetParam();
  const double hours = c.wn > 5e-4 ? 6.0 : 25.0;
  const LoopRun raw = close_loop(maneuver(c.to_deg, c.wn, 1.0, false), c.from_deg, hours * 3600, {});
  const LoopRun est = close_loop(maneuver(c.to_deg, c.wn, 1.0, true), c.from_deg, hours * 3600, {});
  std::printf("%s: settle raw %.3f h, estimate %.3f h; Res_u raw %.1f..%.1f, estimate %.1f..%.1f "
              "Ohm; max |theta_est - theta_raw| %.4f deg; final error %.5f deg\n",
              c.name, raw.settle_s / 3600, est.settle_s / 3600, raw.min_cmd, raw.max_cmd,
              est.min_cmd, est.max_cmd, max_dev_deg(raw, est, 0.0),
              rad_to_deg(wrap_angle_rad(est.theta_rad.back() - deg_to_rad(c.to_deg))));
  EXPECT_FALSE(raw.last.estimator_running);
  EXPECT_EQ(Params{}.estimator.enabled, 1u) << "the default: the law acts on the estimate";
  EXPECT_TRUE(est.last.estimator_running);
  EXPECT_TRUE(est.last.estimating);
  EXPECT_TRUE(est.all_valid);
  EXPECT_EQ(est.last.mode, Mode::Maneuver);
  EXPECT_EQ(est.counters.safe_entries, 0u);
  EXPECT_EQ(est.counters.coast_cycles, 0u);
  // The paper's numbers with the reference tolerances (README: the raw controller's figures).
  EXPECT_NEAR(est.settle_s, raw.settle_s, 0.02 * 3600) << "settle time within 0.02 h";
  EXPECT_LT(est.settle_s, hours * 3600);
  EXPECT_NEAR(est.max_cmd, raw.max_cmd, 0.01 * raw.max_cmd);
  EXPECT_LT(std::fabs(wrap_angle_rad(est.theta_rad.back() - deg_to_rad(c.to_deg))),
            deg_to_rad(0.02));
  EXPECT_LT(max_dev_deg(raw, est, 0.0), 0.1);
}

INSTANTIATE_TEST_SUITE_P(
    Figs567, EstimatorPaperManeuvers,
    ::testing::Values(Paper{"Fig6", -82.82, -14.08, 1.7e-4}, Paper{"Fig5", -165.93, -14.08, 1.7e-4},
                      Paper{"Fig7", -176.0, -100.0, 1e-3}),
    [](const ::testing::TestParamInfo<Paper>& i) { return std::string(i.param.name); });

// The campaign's window: faults at 10000 s, cleared at 13000 s, 10 s cycles, Fig. 6.
constexpr double kFrom = 10000.0, kTo = 13000.0, kEnd = 40000.0;
bool in_window(double t) { return t >= kFrom && t < kTo; }

struct FaultCase {
  const char* name;
  Sensor sensor;
  double goal_deg;
};

LoopRun fig6_fault(bool estimator, const Sensor& s) {
  return close_loop(maneuver(-14.08, 1.7e-4, 10.0, estimator), -82.82, kEnd, s);
}

class EstimatorCoastsThroughSensorFaults : public ::testing::TestWithParam<int> {};

std::vector<FaultCase> fault_cases() {
  const double bias = deg_to_rad(10.0);
  return {
      {"bias_10deg",
       [bias](double t, const TetherState& x, TetherState& s) {
         if (in_window(t)) s.theta_rad = wrap_angle_rad(x.theta_rad + bias);
         return true;
       },
       2.0},
      {"dropout", [](double t, const TetherState&, TetherState&) { return !in_window(t); }, 1.0},
      {"nan",
       [](double t, const TetherState&, TetherState& s) {
         if (in_window(t)) s.theta_rad = std::numeric_limits<double>::quiet_NaN();
         return true;
       },
       1.0},
      {"stuck_zero_rate",
       [](double t, const TetherState&, TetherState& s) {
         if (in_window(t)) s = TetherState{deg_to_rad(-48.0), 0.0};
         return true;
       },
       2.0},
      {"drift_ramp",
       [](double t, const TetherState& x, TetherState& s) {
         if (in_window(t)) s.theta_rad = x.theta_rad + 1e-5 * (t - kFrom);  // 0.57 deg / 1000 s
         return true;
       },
       2.0},
  };
}

TEST_P(EstimatorCoastsThroughSensorFaults, StaysInManeuverOnThePredictionAndRecovers) {
  const FaultCase c = fault_cases()[static_cast<size_t>(GetParam())];
  const LoopRun clean = fig6_fault(true, {});
  const LoopRun raw = fig6_fault(false, c.sensor);
  const LoopRun est = fig6_fault(true, c.sensor);
  const double dev_raw = max_dev_deg(raw, clean, kFrom);
  const double dev_est = max_dev_deg(est, clean, kFrom);
  std::printf("%-16s max deviation from the fault-free path: raw %.3f deg, estimator %.3f deg; "
              "coasted %.0f s, SAFE entries %llu, restarts %llu, largest estimate step %.2e rad\n",
              c.name, dev_raw, dev_est, est.counters.coast_s,
              static_cast<unsigned long long>(est.counters.safe_entries),
              static_cast<unsigned long long>(est.counters.estimator_restarts),
              est.max_hat_step_rad);
  EXPECT_LT(dev_est, c.goal_deg);
  EXPECT_GT(est.counters.coast_cycles, 0u) << "the sensor was isolated and the maneuver coasted";
  EXPECT_EQ(est.counters.safe_entries, 0u);
  EXPECT_EQ(est.counters.estimator_restarts, 0u);
  EXPECT_EQ(est.last.mode, Mode::Maneuver);
  EXPECT_TRUE(est.last.estimating) << "trusted again after the fault cleared";
  EXPECT_TRUE(est.all_valid);
  // Never a jump: each cycle's estimate is within 0.05 deg of the last one moved by its rate.
  EXPECT_LT(est.max_hat_step_rad, deg_to_rad(0.05));
}

INSTANTIATE_TEST_SUITE_P(Campaign, EstimatorCoastsThroughSensorFaults, ::testing::Range(0, 5),
                         [](const ::testing::TestParamInfo<int>& i) {
                           return std::string(fault_cases()[static_cast<size_t>(i.param)].name);
                         });

TEST(ControllerEstimator, ABiasPresentFromTheStartIsEstimatedAndTheManeuverSettles) {
  const double bias = deg_to_rad(2.0);
  const Sensor biased = [bias](double, const TetherState& x, TetherState& s) {
    s.theta_rad = wrap_angle_rad(x.theta_rad + bias);
    return true;
  };
  const auto fly = [&](bool estimator, const Sensor& s) {
    return close_loop(maneuver(-14.08, 1.7e-4, 10.0, estimator), -82.82, 90000.0, s);
  };
  const LoopRun clean = fly(true, {});
  const LoopRun raw = fly(false, biased);
  const LoopRun est = fly(true, biased);
  const double final_raw = rad_to_deg(raw.theta_rad.back()) + 14.08;
  const double final_est = rad_to_deg(est.theta_rad.back()) + 14.08;
  std::printf("2 deg bias from the start: bias estimate %.4f deg, final error raw "
              "%.3f deg, estimator %.3f deg; max deviation raw %.3f, estimator %.3f deg\n",
              rad_to_deg(est.last.bias_hat_rad), final_raw, final_est,
              max_dev_deg(raw, clean, 0.0), max_dev_deg(est, clean, 0.0));
  EXPECT_NEAR(est.last.bias_hat_rad, bias, deg_to_rad(0.05));
  EXPECT_LT(std::fabs(final_est), 0.1);
  EXPECT_GT(std::fabs(final_raw), 1.0) << "the raw controller flies to the biased angle";
}

TEST(ControllerEstimator, CoastingEndsInSafeWhenSigmaPassesTheBoundAndSafeDampsOnTheEstimate) {
  // A dropout that never ends, from 10000 s: how long each coast bound lets the maneuver fly on
  // the prediction (10 s cycles, the default process noise).
  for (const double bound_rad : {1.75e-4, 3.5e-4, 8.7e-4, 1.75e-3, 1.75e-2}) {
    Params p = maneuver(-14.08, 1.7e-4, 10.0, true);
    p.estimator.fdi_coast_sigma_theta_rad = bound_rad;
    const LoopRun r = close_loop(p, -82.82, 90000.0, [](double t, const TetherState&, TetherState&) {
      return t < kFrom;
    });
    std::printf("endless dropout, coast bound %.4f deg: coasted %.0f s, SAFE entries %llu, SAFE "
                "damping cycles %llu, final mode %s, final sigma %.4f deg, final error %.3f deg\n",
                rad_to_deg(bound_rad), r.counters.coast_s,
                static_cast<unsigned long long>(r.counters.fdi_safe_entries),
                static_cast<unsigned long long>(r.counters.safe_damping_cycles),
                to_string(r.last.mode), rad_to_deg(r.last.sigma_theta_rad),
                rad_to_deg(r.theta_rad.back()) + 14.08);
    EXPECT_TRUE(r.all_valid);
    if (r.counters.fdi_safe_entries > 0) {
      EXPECT_EQ(r.last.mode, Mode::Safe);
      EXPECT_GT(r.counters.safe_damping_cycles, 0u) << "SAFE damps on the estimate";
    } else {
      EXPECT_EQ(r.last.mode, Mode::Maneuver);
      EXPECT_TRUE(r.last.coasting);
    }
    if (bound_rad == 8.7e-4) {
      EXPECT_GT(r.counters.coast_s, 3000.0) << "the campaign's 50-minute outage is coasted";
      EXPECT_EQ(r.counters.fdi_safe_entries, 1u) << "and a longer one ends in SAFE";
    }
  }
}

TEST(ControllerEstimator, ATrueTetherTenPercentLongerThanTheModelIsNotTakenForASensorFault) {
  Params p = maneuver(-14.08, 1.7e-4, 10.0, true);
  p.tether.length_m = 5500.0;  // truth; the model keeps 5000 m
  Params q = p;
  q.estimator.enabled = 0;
  const LoopRun est = close_loop(p, -82.82, 90000.0, {});
  const LoopRun raw = close_loop(q, -82.82, 90000.0, {});
  std::printf("truth 10%% longer: final angle raw %.3f deg, estimator %.3f deg; Res_i estimate "
              "%.2f Ohm (model 43.61, truth 47.97); coasted %.0f s, SAFE entries %llu, sensor %s\n",
              rad_to_deg(raw.theta_rad.back()), rad_to_deg(est.theta_rad.back()),
              est.last.res_i_hat_ohm, est.counters.coast_s,
              static_cast<unsigned long long>(est.counters.safe_entries),
              to_string(est.last.sensor_health));
  EXPECT_EQ(est.counters.coast_cycles, 0u) << "no false isolation";
  EXPECT_EQ(est.counters.safe_entries, 0u);
  EXPECT_EQ(est.last.mode, Mode::Maneuver);
  EXPECT_TRUE(est.all_valid);
}

TEST(ControllerEstimatorRealTime, ADropoutIsCoastedWithLateCommandsAndSlippedCycles) {
  const auto dropout = [](double t, const TetherState&, TetherState&) { return !(t >= 10000.0 && t < 13000.0); };
  const Params p = maneuver(-14.08, 1.7e-4, 10.0, true);
  for (const Timing tm : {Timing{0.0, 0, false}, Timing{0.3, 0, false}, Timing{0.0, 7, false},
                          Timing{0.0, 7, true}, Timing{0.3, 7, true}}) {
    const LoopRun clean = close_loop_rt(p, -82.82, 40000.0, {}, tm);
    const LoopRun drop = close_loop_rt(p, -82.82, 40000.0, dropout, tm);
    const double dev = max_dev_time_deg(drop, clean, 10000.0);
    std::printf("dropout 10000-13000 s, command %.1f period late, a slip every %d cycles%s: max "
                "deviation %.3f deg, coasted %.0f s\n",
                tm.cmd_delay_frac, tm.slip_every, tm.slip_late ? " (handed on one cycle late)" : "", dev,
                drop.counters.coast_s);
    EXPECT_LT(dev, 0.1);
    EXPECT_GT(drop.counters.coast_s, 3000.0);
    EXPECT_EQ(drop.counters.safe_entries, 0u);
    EXPECT_EQ(drop.last.mode, Mode::Maneuver);
  }
}

// The controller closed around the truth plant (plant::Plant: its effects, its sensor model, its
// actuator), 10 s cycles as the campaign, the plant's telemetry (applied resistance) every cycle.
struct TruthRun {
  std::vector<double> t_s, theta_rad, res_i_true, res_i_hat, bias_hat;
  ControllerOutput last{};
  ControllerCounters counters{};
  double settle_s = 0.0;
};

TruthRun fly_truth(const Params& p, double from_deg, double duration_s) {
  Controller ctl(model_physics(p), SafetyParams{}, ModeRequest::Maneuver);
  const Physics truth = truth_physics(p);
  plant::Plant pl(p, deg_to_rad(from_deg), plant::equilibrium_input(truth, deg_to_rad(from_deg)));
  const double dt = p.controller.period_s;
  const double target = deg_to_rad(p.controller.target_deg);
  TruthRun r;
  const auto n = static_cast<long>(std::llround(duration_s / dt));
  for (long k = 0; k <= n; ++k) {
    SensedInput in;
    const std::optional<plant::SensorReading> z = pl.sense();
    in.has_sample = z.has_value();
    if (z) {
      in.sample_time_s = z->t_s;
      in.x = TetherState{z->theta_rad, z->rate_rad_s};
    }
    in.sample_counter = static_cast<uint32_t>(k);
    const ResistorInput applied = pl.actuator().applied;
    in.has_actuator = true;
    in.open_circuit = applied.open_circuit;
    in.res_applied_ohm = applied.open_circuit ? 0.0 : applied.res_u_ohm;
    const ControllerOutput o = ctl.step(in, k == 0 ? 0.0 : dt);
    if (o.setpoint_valid) pl.command(o.command);
    const double th = pl.state().x.theta_rad;
    r.t_s.push_back(pl.state().t_s);
    r.theta_rad.push_back(th);
    r.res_i_true.push_back(pl.res_i_ohm());
    r.res_i_hat.push_back(o.res_i_hat_ohm);
    r.bias_hat.push_back(o.bias_hat_rad);
    if (std::fabs(wrap_angle_rad(th - target)) > deg_to_rad(0.1)) r.settle_s = pl.state().t_s;
    r.last = o;
    if (k < n) pl.step(dt);
  }
  r.counters = ctl.counters();
  return r;
}

// The first time after which |a - b| stays within tol until the end (-1: never).
double converged_after(const std::vector<double>& t, const std::vector<double>& a,
                       const std::vector<double>& b, double tol) {
  double last_out = -1.0;
  for (size_t i = 0; i < t.size(); ++i) {
    if (!(std::fabs(a[i] - b[i]) <= tol)) last_out = t[i];
  }
  return last_out < t.back() ? last_out : -1.0;
}

Params fig6_truth(bool law_res_i) {
  Params p = maneuver(-14.08, 1.7e-4, 10.0, true);
  p.plant.step_s = 10.0;
  p.sensor.period_s = 10.0;
  p.estimator.law_res_i = law_res_i ? 1 : 0;
  return p;
}

TEST(ControllerEstimatorTruth, WithATetherTenPercentLongerTheLawOnTheEstimatedResIEndsNearerTheTarget) {
  const auto fly = [](bool law_res_i) {
    Params p = fig6_truth(law_res_i);
    p.tether.length_m = 5500.0;  // truth; the model keeps 5000 m
    return fly_truth(p, -82.82, 90000.0);
  };
  const TruthRun model_res_i = fly(false);
  const TruthRun est_res_i = fly(true);
  const double t05 = converged_after(est_res_i.t_s, est_res_i.res_i_hat, est_res_i.res_i_true, 0.5);
  const double t01 = converged_after(est_res_i.t_s, est_res_i.res_i_hat, est_res_i.res_i_true, 0.1);
  std::printf("truth 10%% longer: Res_i estimate within 0.5 Ohm after %.0f s, within 0.1 Ohm after %.0f s; "
              "bias estimate %.4f deg\n", t05, t01, rad_to_deg(est_res_i.last.bias_hat_rad));
  const double end_model = rad_to_deg(model_res_i.theta_rad.back());
  const double end_est = rad_to_deg(est_res_i.theta_rad.back());
  std::printf("truth 10%% longer, 25 h: final angle %.3f deg with the model's Res_i in Eq. 13, %.3f deg "
              "with the estimate (Res_i estimate %.3f Ohm, truth %.3f; settled %.2f h)\n",
              end_model, end_est, est_res_i.last.res_i_hat_ohm, est_res_i.res_i_true.back(),
              est_res_i.settle_s / 3600.0);
  EXPECT_NEAR(end_model, -9.65, 0.1) << "README: the paper's law ends at -9.65 deg";
  EXPECT_LT(std::fabs(end_est + 14.08), std::fabs(end_model + 14.08)) << "the estimate helps";
  EXPECT_NEAR(est_res_i.last.res_i_hat_ohm, est_res_i.res_i_true.back(), 0.05 * est_res_i.res_i_true.back());
  EXPECT_EQ(est_res_i.counters.safe_entries, 0u);
  EXPECT_EQ(est_res_i.counters.coast_cycles, 0u);
}

TEST(ControllerEstimatorTruth, WithTheThermalTetherResIIsTrackedAndTheManeuverSettles) {
  const auto fly = [](bool law_res_i) {
    Params p = fig6_truth(law_res_i);
    p.tether.thermal = 1;
    return fly_truth(p, -82.82, 90000.0);
  };
  const TruthRun model_res_i = fly(false);
  const TruthRun r = fly(true);
  double worst_late = 0.0, sum2 = 0.0;
  int n = 0;
  for (size_t i = 0; i < r.t_s.size(); ++i) {
    if (r.t_s[i] < 20.0 * 3600.0) continue;
    const double e = r.res_i_hat[i] - r.res_i_true[i];
    worst_late = std::fmax(worst_late, std::fabs(e));
    sum2 += e * e;
    ++n;
  }
  const double rms = std::sqrt(sum2 / n);
  std::printf("thermal truth: Res_i %.1f..%.1f Ohm; estimate 20-25 h error rms %.3f max %.3f Ohm, "
              "bias estimate %.4f deg; final angle %.3f deg with the estimate, %.3f deg with the model's "
              "Res_i; settled %.2f h / %.2f h; SAFE %llu, coast cycles %llu\n",
              *std::min_element(r.res_i_true.begin(), r.res_i_true.end()),
              *std::max_element(r.res_i_true.begin(), r.res_i_true.end()), rms, worst_late,
              rad_to_deg(r.last.bias_hat_rad),
              rad_to_deg(r.theta_rad.back()), rad_to_deg(model_res_i.theta_rad.back()), r.settle_s / 3600.0,
              model_res_i.settle_s / 3600.0, static_cast<unsigned long long>(r.counters.safe_entries),
              static_cast<unsigned long long>(r.counters.coast_cycles));
  // Measured: the estimate follows the orbit's heating only roughly (rms 3.9 Ohm of a 19 Ohm
  // swing): near rest a Res_i error and an angle bias shift the sample alike, so the two states
  // share the signal; a larger res_i_walk makes it worse (3e-3 Ohm/sqrt(s): rms 11.7 Ohm, 1e-2:
  // 39.8). Still the law on it ends 0.08 deg off the target where the model's Res_i ends 7 deg off.
  EXPECT_LT(rms, 0.5 * (*std::max_element(r.res_i_true.begin(), r.res_i_true.end()) -
                        *std::min_element(r.res_i_true.begin(), r.res_i_true.end())))
      << "the estimate follows the heating better than a constant in the middle of the swing would";
  EXPECT_LT(std::fabs(rad_to_deg(r.theta_rad.back()) + 14.08), 0.5);
  EXPECT_LE(std::fabs(rad_to_deg(r.theta_rad.back()) + 14.08),
            std::fabs(rad_to_deg(model_res_i.theta_rad.back()) + 14.08));
  EXPECT_EQ(r.counters.safe_entries, 0u);
}

}  // namespace
}  // namespace tether::fw
