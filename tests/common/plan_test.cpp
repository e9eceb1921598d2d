// Minimum-time planner and tracking law (common/plan.hpp).
#include "common/plan.hpp"

#include "common/equilibria.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

namespace tether {
namespace {

struct PlanCase {
  double from_deg, to_deg;
};
constexpr PlanCase kCases[] = {{-82.82, -14.08}, {-176.0, -100.0}, {-165.93, -14.08}};

Physics paper() { return model_physics(Params{}); }

std::unique_ptr<Plan> plan(const Physics& ph, PlanCase c, double authority, bool coast_brake = false) {
  const TetherState s{deg_to_rad(c.from_deg), 0.0};
  return std::make_unique<Plan>(coast_brake
                                    ? plan_coast_brake(ph, 0.0, s, deg_to_rad(c.to_deg), authority)
                                    : plan_min_time(ph, 0.0, s, deg_to_rad(c.to_deg), authority));
}

TEST(Plan, EndStateIsTheTargetAtRest) {
  const Physics ph = paper();
  for (const PlanCase c : kCases) {
    const auto p = plan(ph, c, 0.9);
    ASSERT_TRUE(p->ok) << c.from_deg << " -> " << c.to_deg << ": " << p->reason;
    // The sampled re-integration of the arcs, not the shooting's own end point.
    EXPECT_NEAR(p->samples.back().theta_rad, deg_to_rad(c.to_deg), 1e-5) << c.from_deg;
    EXPECT_NEAR(p->samples.back().rate_rad_s, 0.0, 1e-7) << c.from_deg;
    EXPECT_NEAR(p->samples.front().theta_rad, deg_to_rad(c.from_deg), 0.0);
    // At rest on an equilibrium of G_f: the plan ends where holding G_f keeps it.
    const PlanPoint after = plan_point(ph, *p, p->duration_s + 100.0);
    const double acc = ph.derivatives_conductance(0.0, TetherState{after.theta_rad, 0.0},
                                                  after.conductance_S).rate_rad_s;
    EXPECT_NEAR(acc, 0.0, 1e-12);
  }
}

TEST(Plan, ASampledRestWithRoundingInTheRateIsRest) {
  // One RK4 step at an equilibrium leaves a rate of order 1e-18 rad/s: the same plan.
  const Physics ph = paper();
  const auto exact = plan(ph, kCases[1], 0.9);
  ASSERT_TRUE(exact->ok);
  for (const double rate : {1e-18, -1e-14}) {
    const Plan p = plan_min_time(ph, 0.0, TetherState{deg_to_rad(-176.0), rate},
                                 deg_to_rad(-100.0), 0.9);
    ASSERT_TRUE(p.ok) << rate << ": " << p.reason;
    EXPECT_NEAR(p.duration_s, exact->duration_s, 1e-3) << rate;
  }
}

TEST(Plan, BoundsHoldAlongThePlan) {
  const Physics ph = paper();
  const double res_max = ph.params().actuator.res_u_max_ohm;
  for (const double authority : {0.7, 1.0}) {
    for (const PlanCase c : kCases) {
      const auto p = plan(ph, c, authority);
      ASSERT_TRUE(p->ok) << p->reason;
      EXPECT_GE(p->bounds.g_lo_S, p->bounds.g_act_lo_S * (1.0 - 1e-12));
      EXPECT_LE(p->bounds.g_hi_S, p->bounds.g_act_hi_S * (1.0 + 1e-12));
      for (int k = 0; k < 2000; ++k) {
        const PlanPoint q = plan_point(ph, *p, p->duration_s * k / 2000.0);
        ASSERT_GE(q.conductance_S, p->bounds.g_lo_S * (1.0 - 1e-12));
        ASSERT_LE(q.conductance_S, p->bounds.g_hi_S * (1.0 + 1e-12));
        const double r = res_u_of_conductance(ph, q.conductance_S);
        ASSERT_GE(r, -1e-9);
        ASSERT_LE(r, res_max * (1.0 + 1e-9));
      }
    }
  }
}

TEST(Plan, NoSlowerThanCoastAndBrakeForTheSameMargin) {
  const Physics ph = paper();
  int compared = 0;
  for (const double authority : {0.8, 1.0}) {
    for (const PlanCase c : kCases) {
      const auto m = plan(ph, c, authority);
      const auto cb = plan(ph, c, authority, true);
      ASSERT_TRUE(m->ok);
      if (!cb->ok) continue;  // -165.93 -> -14.08 crosses -90 deg: no two-arc solution
      EXPECT_LE(m->duration_s, cb->duration_s + 1e-6) << c.from_deg << " at " << authority;
      ++compared;
    }
  }
  EXPECT_GE(compared, 4);
}

TEST(Plan, AgreesWithTheIndependentShootingResults) {
  // Full authority: coast-and-brake about 0.6 h (-82.82 -> -14.08), short-then-open about
  // 0.55 h (-176 -> -100); -165.93 -> -14.08 quoted at about 1.4 h, which the three-arc
  // solution beats.
  const Physics ph = paper();
  const auto a = plan(ph, kCases[0], 1.0);
  const auto b = plan(ph, kCases[1], 1.0);
  const auto c = plan(ph, kCases[2], 1.0);
  ASSERT_TRUE(a->ok && b->ok && c->ok);
  EXPECT_NEAR(a->duration_s / 3600.0, 0.6, 0.05);
  EXPECT_STREQ(plan_structure(*a), "low-high");
  EXPECT_NEAR(b->duration_s / 3600.0, 0.55, 0.03);
  EXPECT_STREQ(plan_structure(*b), "high-low");
  EXPECT_LE(c->duration_s / 3600.0, 1.4);
  EXPECT_STREQ(plan_structure(*c), "high-low-high");
}

TEST(Plan, PhasePlaneBracketsFindTheSamePlanAsTheGridScan) {
  // A circular orbit brackets the switch from the phase-plane crossings; any other orbit scans
  // the switch interval. An orbit with eccentricity 1e-12 is the same physics to rounding.
  Params pe;
  pe.orbit.eccentricity = 1e-12;
  const Physics circ{Params{}};
  const Physics ecc{pe};
  ASSERT_TRUE(circ.circular());
  ASSERT_FALSE(ecc.circular());
  const auto a = plan(circ, kCases[0], 0.9);
  const auto b = plan(ecc, kCases[0], 0.9);
  ASSERT_TRUE(a->ok && b->ok);
  EXPECT_STREQ(plan_structure(*a), plan_structure(*b));
  EXPECT_NEAR(a->duration_s, b->duration_s, 1e-3);
  EXPECT_NEAR(a->arcs[0].duration_s, b->arcs[0].duration_s, 1e-3);
}

TEST(PlanJob, SlicedPlanEqualsTheWholePlan) {
  const Physics ph = paper();
  for (const PlanCase c : kCases) {
    const auto whole = plan(ph, c, 0.9);
    auto job = std::make_unique<PlanJob>();
    job->begin(ph, 0.0, TetherState{deg_to_rad(c.from_deg), 0.0}, deg_to_rad(c.to_deg), 0.9);
    int slices = 0;
    while (!job->step(ph)) ++slices;
    ++slices;
    EXPECT_EQ(slices, kPlanSlices) << c.from_deg;
    ASSERT_TRUE(job->plan().ok);
    EXPECT_EQ(job->plan().duration_s, whole->duration_s) << c.from_deg;
    EXPECT_EQ(job->plan().n_arcs, whole->n_arcs);
    EXPECT_EQ(job->plan().samples.back().theta_rad, whole->samples.back().theta_rad);
  }
  // An invalid request is final at begin(): no slice runs.
  auto bad = std::make_unique<PlanJob>();
  bad->begin(ph, 0.0, TetherState{deg_to_rad(-82.82), 0.0}, deg_to_rad(60.0), 0.9);
  EXPECT_TRUE(bad->done());
  EXPECT_FALSE(bad->plan().ok);
}

TEST(Plan, MinimumTimeFallsAsTheMarginGrows) {
  const Physics ph = paper();
  for (const PlanCase c : {kCases[0], kCases[2]}) {
    double prev = 1e30;
    for (const double authority : {0.7, 0.85, 1.0}) {
      const auto p = plan(ph, c, authority);
      ASSERT_TRUE(p->ok) << authority;
      EXPECT_LT(p->duration_s, prev) << c.from_deg << " at authority " << authority;
      prev = p->duration_s;
    }
  }
}

TEST(Plan, TrajectoryObeysTheDynamics) {
  // Central differences of the sampled rate equal the planned acceleration f + b G (away from
  // the switches); the libration energy is not conserved except on open-circuit arcs.
  const Physics ph = paper();
  const auto p = plan(ph, kCases[0], 1.0);
  ASSERT_TRUE(p->ok);
  const double h = p->sample_dt_s;
  int checked = 0;
  for (int k = 1; k < kPlanSamples; ++k) {
    const double t = k * h;
    if (std::fabs(t - p->arcs[0].duration_s) < 2.0 * h) continue;
    const double fd = (p->samples[static_cast<size_t>(k + 1)].rate_rad_s -
                       p->samples[static_cast<size_t>(k - 1)].rate_rad_s) / (2.0 * h);
    const PlanPoint q = plan_point(ph, *p, t);
    ASSERT_NEAR(fd, q.accel_rad_s2, 1e-3 * std::fabs(q.accel_rad_s2) + 1e-11) << t;
    ++checked;
  }
  EXPECT_GT(checked, kPlanSamples - 10);
  EXPECT_GT(p->energy_J, 0.0);
}

TEST(Plan, NoPlanForATargetThatIsNotAStableEquilibrium) {
  const Physics ph = paper();
  for (const double to_deg : {0.0, -90.0, 90.0, 180.0}) {
    const auto p = plan(ph, PlanCase{-82.82, to_deg}, 0.9);
    EXPECT_FALSE(p->ok) << to_deg;
    EXPECT_STRNE(p->reason, "") << to_deg;
  }
  // Out of reach: with half the range the coast conductance holds the tether near -82 deg.
  const auto reach = plan(ph, PlanCase{-82.82, -14.08}, 0.5);
  EXPECT_FALSE(reach->ok);
  EXPECT_STRNE(reach->reason, "");
  const auto same = plan(ph, PlanCase{-14.08, -14.08}, 0.9);
  EXPECT_FALSE(same->ok);
  EXPECT_THROW(plan_bounds(ph, 0.0), std::invalid_argument);
  EXPECT_THROW(plan_bounds(ph, 1.5), std::invalid_argument);
}

TEST(TrackingLaw, OnThePlanItCommandsThePlannedConductance) {
  const Physics ph = paper();
  const auto p = plan(ph, kCases[2], 0.9);
  ASSERT_TRUE(p->ok);
  for (int k = 0; k < 200; ++k) {
    const PlanPoint q = plan_point(ph, *p, p->duration_s * k / 200.0);
    const ControlOutput u = tracking_law(ph, 0.0, TetherState{q.theta_rad, q.rate_rad_s}, q,
                                         p->bounds, TrackingGains{});
    EXPECT_EQ(u.saturation, Saturation::None);
    EXPECT_NEAR(u.command.res_u_ohm, res_u_of_conductance(ph, q.conductance_S),
                1e-6 * (1.0 + res_u_of_conductance(ph, q.conductance_S)));
  }
}

TEST(TrackingLaw, NoPoleNearMinus90Degrees) {
  // Where the electrodynamic torque vanishes (cos theta = -L/2r, about -90 deg) the feedback
  // fades to the feedforward; the command stays finite and in range for any error.
  const Physics ph = paper();
  const PlanBounds b = plan_bounds(ph, 0.9);
  const double res_max = ph.params().actuator.res_u_max_ohm;
  for (double th = -92.0; th <= -88.0; th += 0.01) {
    for (const double e_deg : {-1.0, -0.1, 0.1, 1.0}) {
      const PlanPoint ref{deg_to_rad(th), 1e-4, 0.0, 0.5 * (b.g_lo_S + b.g_hi_S)};
      const TetherState x{deg_to_rad(th + e_deg), 1e-4};
      const ControlOutput u = tracking_law(ph, 0.0, x, ref, b, TrackingGains{});
      ASSERT_TRUE(std::isfinite(u.command.res_u_ohm));
      ASSERT_GE(u.command.res_u_ohm, 0.0);
      ASSERT_LE(u.command.res_u_ohm, res_max);
      ASSERT_FALSE(u.command.open_circuit);
    }
  }
}

TEST(MinTimeTracker, ClosedLoopMeetsTheIssueTimesWithoutSaturation) {
  const Physics ph = paper();
  const double limits_h[] = {1.0, 1.0, 2.0};
  for (size_t i = 0; i < 3; ++i) {
    const PlanCase c = kCases[i];
    const MinTimeManeuver m = simulate_mintime_maneuver(
        ph, ph, deg_to_rad(c.from_deg), deg_to_rad(c.to_deg), MinTimeConfig{}, 3.0 * 3600.0, 1.0,
        nullptr);
    ASSERT_TRUE(m.plan_ok);
    EXPECT_TRUE(m.result.settled) << c.from_deg;
    EXPECT_LE(m.result.settle_time_s / 3600.0, limits_h[i]) << c.from_deg;
    EXPECT_NEAR(m.result.final_theta_rad, deg_to_rad(c.to_deg), deg_to_rad(0.01));
    EXPECT_EQ(m.result.saturated_s, 0.0);
    EXPECT_TRUE(m.result.res_u_in_range);
    EXPECT_GE(m.result.min_res_u_ohm, 0.0);
    EXPECT_LE(m.result.max_res_u_ohm, ph.params().actuator.res_u_max_ohm);
    EXPECT_EQ(m.replans, 0u);
    EXPECT_EQ(m.corrections, 0u);  // model = truth: the ED scale seen is the model's
    EXPECT_EQ(m.ed_scale, 1.0);
  }
}

TEST(MinTimeTracker, RePlansFromTheMeasuredStateWhenItDrifts) {
  const Physics ph = paper();
  auto tr = std::make_unique<MinTimeTracker>();
  MinTimeConfig cfg;
  ASSERT_TRUE(tr->start(ph, 0.0, TetherState{deg_to_rad(-82.82), 0.0}, deg_to_rad(-14.08), cfg));
  const PlanPoint q = plan_point(ph, tr->plan(), 600.0);
  const TetherState off{q.theta_rad + deg_to_rad(5.0), q.rate_rad_s};
  const ControlOutput u = tr->step(ph, 600.0, off);
  EXPECT_EQ(tr->replans(), 1u);
  EXPECT_DOUBLE_EQ(tr->plan().start.theta_rad, off.theta_rad);
  EXPECT_DOUBLE_EQ(tr->plan().start.rate_rad_s, off.rate_rad_s);
  EXPECT_DOUBLE_EQ(tr->plan().t0_s, 600.0);
  EXPECT_EQ(u.saturation, Saturation::None);
  // Within the threshold: no re-plan.
  const PlanPoint q2 = plan_point(ph, tr->plan(), 60.0);
  tr->step(ph, 660.0, TetherState{q2.theta_rad + deg_to_rad(1.0), q2.rate_rad_s});
  EXPECT_EQ(tr->replans(), 1u);
}

TEST(MinTimeTracker, SlicedPlanningHoldsTheStartAtRestThenFliesThePlan) {
  // Sliced: the first kPlanSlices - 1 steps hold the start's equilibrium resistance (the tether
  // stays at rest), the plan is adopted at the kPlanSlices-th step and starts there.
  const Physics ph = paper();
  auto tr = std::make_unique<MinTimeTracker>();
  MinTimeConfig cfg;
  cfg.sliced = true;
  const TetherState x0{deg_to_rad(-82.82), 0.0};
  ASSERT_TRUE(tr->start(ph, 100.0, x0, deg_to_rad(-14.08), cfg));
  EXPECT_TRUE(tr->planning());
  const ResistanceResult eq = equilibrium_resistance(ph, x0.theta_rad);
  TetherState x = x0;
  double t = 100.0;
  for (int k = 0; k + 1 < kPlanSlices; ++k) {
    const ControlOutput u = tr->step(ph, t, x);
    EXPECT_FALSE(tr->has_plan());
    EXPECT_NEAR(u.command.res_u_ohm, eq.res_u_ohm, 1e-9);
    x = rk4_step(ph, t, x, u.command, 1.0);
    t += 1.0;
  }
  EXPECT_NEAR(x.theta_rad, x0.theta_rad, 1e-9);  // still at rest
  tr->step(ph, t, x);
  ASSERT_TRUE(tr->has_plan());
  EXPECT_EQ(tr->plan().t0_s, t);
  EXPECT_EQ(tr->slices(), static_cast<uint64_t>(kPlanSlices));
  const Plan whole = plan_min_time(ph, 0.0, x0, deg_to_rad(-14.08), 0.9);
  EXPECT_NEAR(tr->plan().duration_s, whole.duration_s, 1e-6);
  // A drift begins a sliced re-plan: the old plan is flown until it is ready.
  const PlanPoint q = plan_point(ph, tr->plan(), 600.0);
  const TetherState off{q.theta_rad + deg_to_rad(5.0), q.rate_rad_s};
  tr->step(ph, t + 600.0, off);
  EXPECT_TRUE(tr->replanning());
  EXPECT_EQ(tr->replans(), 0u);
  for (int k = 1; k < kPlanSlices; ++k) tr->step(ph, t + 600.0 + k, off);
  EXPECT_EQ(tr->replans(), 0u);
  tr->step(ph, t + 600.0 + kPlanSlices, off);
  EXPECT_EQ(tr->replans(), 1u);
  EXPECT_EQ(tr->plan().t0_s, t + 600.0);  // the time of the request: the state it planned from
  EXPECT_EQ(tr->plan().start.theta_rad, off.theta_rad);
}

TEST(MinTimeTracker, IntegralActionRemovesTheSteadyErrorOfAWrongModel) {
  // Truth tether 10 % longer than the model: without integral action the model's equilibrium
  // conductance leaves the tether 0.01 deg off; with it the error goes to zero, within twice
  // the nominal time, Res_u inside [0, res_u_max]. Without the model correction (which finds
  // the tether's resistance, and with it the equilibrium conductance, by itself).
  const Physics model = paper();
  Params pt;
  pt.tether.length_m = 5500.0;
  const Physics truth{pt};
  const double from = deg_to_rad(-82.82), to = deg_to_rad(-14.08);
  MinTimeConfig pd;
  pd.gains.wi_rad_s = 0.0;
  pd.scale_tol = 0.0;
  MinTimeConfig pid;
  pid.scale_tol = 0.0;
  ASSERT_GT(pid.gains.wi_rad_s, 0.0);
  const MinTimeManeuver nominal = simulate_mintime_maneuver(model, model, from, to, pid, 6.0 * 3600.0, 1.0, nullptr);
  const MinTimeManeuver a = simulate_mintime_maneuver(truth, model, from, to, pd, 6.0 * 3600.0, 1.0, nullptr);
  const MinTimeManeuver b = simulate_mintime_maneuver(truth, model, from, to, pid, 6.0 * 3600.0, 1.0, nullptr);
  ASSERT_TRUE(nominal.plan_ok && a.plan_ok && b.plan_ok);
  EXPECT_GT(std::fabs(a.result.final_theta_rad - to), deg_to_rad(0.005));
  EXPECT_LT(std::fabs(b.result.final_theta_rad - to), deg_to_rad(1e-4));
  EXPECT_TRUE(b.result.settled);
  EXPECT_LE(b.result.settle_time_s, 2.0 * nominal.result.settle_time_s);
  EXPECT_GE(b.result.min_res_u_ohm, 0.0);
  EXPECT_LE(b.result.max_res_u_ohm, model.params().actuator.res_u_max_ohm);
}

TEST(MinTimeTracker, EstimatesTheElectrodynamicScaleOfTheTruth) {
  // A 10 % weaker true dipole: the ED terms are k = 0.9^2 = 0.81 of the model's (B^2), f is
  // unchanged. From the plant's samples alone the tracker finds k, and it stays at 1 when the
  // truth is the model.
  const Physics model = paper();
  Params pt;
  pt.field.dipole_moment_A_m2 *= 0.9;
  const Physics truth{pt};
  for (const Physics* ph : {&model, &truth}) {
    auto tr = std::make_unique<MinTimeTracker>();
    MinTimeConfig cfg;
    cfg.scale_tol = 0.5;  // estimate, do not act
    TetherState x{deg_to_rad(-165.93), 0.0};
    ASSERT_TRUE(tr->start(model, 0.0, x, deg_to_rad(-14.08), cfg));
    for (int k = 0; k < 300; ++k) {
      const ControlOutput u = tr->step(model, k, x);
      x = rk4_step(*ph, k, x, u.command, 1.0);
    }
    const double k_true = ph == &model ? 1.0 : 0.81;
    EXPECT_NEAR(tr->ed_scale_estimate(), k_true, 1e-3 * k_true);
    EXPECT_EQ(tr->corrections(), 0u);
    EXPECT_EQ(tr->ed_scale(), 1.0);
  }
}

TEST(MinTimeTracker, ModelCorrectionKeepsTheCrossingManeuverWithinTwiceNominal) {
  // -165.93 -> -14.08 crosses -90 deg, where the feedback cannot act; with a truth whose ED
  // torque is weaker (a weaker field, a longer tether) the plan's high arcs cannot be followed
  // and the brake comes late. Re-planned for the ED scale it sees, it settles within twice the
  // nominal time; without the correction it does not (the law before the correction).
  const Physics model = paper();
  const double from = deg_to_rad(-165.93), to = deg_to_rad(-14.08);
  const MinTimeConfig on;
  MinTimeConfig off;
  off.scale_tol = 0.0;
  off.error_filter_s = 0.0;  // the law before the correction had no angle-error filter either
  const auto nominal = simulate_mintime_maneuver(model, model, from, to, on, 6.0 * 3600.0, 1.0, nullptr);
  ASSERT_TRUE(nominal.plan_ok && nominal.result.settled);
  Params weak_field, long_tether;
  weak_field.field.dipole_moment_A_m2 *= 0.9;
  long_tether.tether.length_m = 5500.0;
  for (const Params& pt : {weak_field, long_tether}) {
    const Physics truth{pt};
    const auto a = simulate_mintime_maneuver(truth, model, from, to, on, 6.0 * 3600.0, 1.0, nullptr);
    const auto b = simulate_mintime_maneuver(truth, model, from, to, off, 6.0 * 3600.0, 1.0, nullptr);
    ASSERT_TRUE(a.plan_ok && b.plan_ok);
    EXPECT_TRUE(a.result.settled);
    EXPECT_LE(a.result.settle_time_s, 2.0 * nominal.result.settle_time_s);
    EXPECT_GE(a.corrections, 1u);
    // The corrected model's ED term at the short circuit (G = 1/Res_i) is weaker: by the scale
    // (the field) or by a larger internal resistance (the tether).
    EXPECT_LT(a.ed_scale / (1.0 + a.ed_res_offset_ohm / model.derived().res_i_ohm), 0.97);
    EXPECT_NEAR(a.result.final_theta_rad, to, deg_to_rad(1e-3));
    EXPECT_GE(a.result.min_res_u_ohm, 0.0);
    EXPECT_LE(a.result.max_res_u_ohm, model.params().actuator.res_u_max_ohm);
    EXPECT_GT(b.result.settle_time_s, 2.0 * nominal.result.settle_time_s);
    EXPECT_EQ(b.corrections, 0u);
  }
}

TEST(MinTimeTracker, ALongerTetherIsCorrectedForItsResistanceOnceNotSwungBetweenRegimes) {
  // A 10 % longer tether: Res_i is 10 % larger, so the short circuit's ED term is 9 % weaker
  // than the model's and 545 Ohm's only 0.7 %. A pure scale swung between the two near the
  // target (6 corrections, 0.80 h); the two-parameter fit finds the resistance offset and
  // corrects once. As tether-sim runs it (1 s period, hold compensation).
  const Physics model = paper();
  Params pt;
  pt.tether.length_m = 5500.0;
  const Physics truth{pt};
  MinTimeConfig cfg;
  cfg.hold_s = 1.0;
  const double from = deg_to_rad(-82.82), to = deg_to_rad(-14.08);
  const auto m = simulate_mintime_maneuver(truth, model, from, to, cfg, 3.0 * 3600.0, 1.0, nullptr);
  ASSERT_TRUE(m.plan_ok);
  EXPECT_TRUE(m.result.settled);
  EXPECT_LE(m.corrections, 2u);
  EXPECT_GE(m.corrections, 1u);
  const double d_true = truth.derived().res_i_ohm - model.derived().res_i_ohm;  // 4.36 Ohm
  EXPECT_NEAR(m.ed_res_offset_ohm, d_true, 0.15 * d_true);
  EXPECT_NEAR(m.ed_scale, 1.0, 0.02);
  EXPECT_LE(m.result.settle_time_s, 0.75 * 3600.0);
  EXPECT_NEAR(m.result.final_theta_rad, to, deg_to_rad(1e-3));
  // The model itself: no correction at all.
  const auto n = simulate_mintime_maneuver(model, model, from, to, cfg, 3.0 * 3600.0, 1.0, nullptr);
  EXPECT_EQ(n.corrections, 0u);
  EXPECT_EQ(n.ed_res_offset_ohm, 0.0);
}

TEST(TrackingLaw, TheIntegralTermIsLimited) {
  // However large the error integral, its acceleration is at most kIntegralShare of what the
  // actuator band gives, and the command stays inside [0, res_u_max].
  const Physics ph = paper();
  const PlanBounds b = plan_bounds(ph, 0.9);
  const PlanPoint ref{deg_to_rad(-14.08), 0.0, 0.0, 0.5 * (b.g_lo_S + b.g_hi_S)};
  const TetherState x{deg_to_rad(-14.08), 0.0};
  TrackingGains g;
  const ControlOutput lo = tracking_law(ph, 0.0, x, ref, b, g, 1e3);
  const ControlOutput hi = tracking_law(ph, 0.0, x, ref, b, g, 1e9);
  EXPECT_EQ(lo.command.res_u_ohm, hi.command.res_u_ohm);  // both at the limit
  const ControlOutput zero = tracking_law(ph, 0.0, x, ref, b, g, 0.0);
  EXPECT_NE(zero.command.res_u_ohm, hi.command.res_u_ohm);
  for (const ControlOutput& u : {lo, hi, zero}) {
    EXPECT_GE(u.command.res_u_ohm, 0.0);
    EXPECT_LE(u.command.res_u_ohm, ph.params().actuator.res_u_max_ohm);
  }
  EXPECT_GT(tracking_integral_limit(ph, 0.0, b), 0.0);
}

TEST(PlanMeanConductance, IsThePlannedConductanceAveragedOverTheInterval) {
  const Physics ph = paper();
  const auto p = plan(ph, kCases[0], 0.9);
  ASSERT_TRUE(p->ok);
  ASSERT_GE(p->n_arcs, 2);
  const double g0 = p->arcs[0].conductance_S, g1 = p->arcs[1].conductance_S;
  const double s = p->arcs[0].duration_s;
  // Inside an arc: its conductance; across the switch: the time-weighted mix.
  EXPECT_DOUBLE_EQ(plan_mean_conductance(*p, 10.0, 20.0), g0);
  EXPECT_NEAR(plan_mean_conductance(*p, s - 3.0, s + 7.0), 0.3 * g0 + 0.7 * g1, 1e-12 * g1);
  // Before the start the first arc, after the end the target's equilibrium conductance.
  EXPECT_DOUBLE_EQ(plan_mean_conductance(*p, -10.0, 0.0), g0);
  EXPECT_DOUBLE_EQ(plan_mean_conductance(*p, p->duration_s, p->duration_s + 10.0), p->g_final_S);
  // An empty interval: the conductance at its instant (plan_point's).
  EXPECT_DOUBLE_EQ(plan_mean_conductance(*p, s + 1.0, s + 1.0), plan_point(ph, *p, s + 1.0).conductance_S);
  // The integral over the whole plan is the sum of the arcs' G tau.
  double sum = 0.0;
  for (int i = 0; i < p->n_arcs; ++i) sum += p->arcs[static_cast<size_t>(i)].conductance_S * p->arcs[static_cast<size_t>(i)].duration_s;
  EXPECT_NEAR(plan_mean_conductance(*p, 0.0, p->duration_s) * p->duration_s, sum, 1e-9 * sum);
}

TEST(MinTimeTracker, PredictsTheStateWhereItsCommandApplies) {
  // With a latency, the law acts on the state at the application time, integrated from the
  // sample through the commands already sent (the previous one is still in force there).
  const Physics ph = paper();
  auto tr = std::make_unique<MinTimeTracker>();
  MinTimeConfig cfg;
  cfg.hold_s = 10.0;
  TetherState x{deg_to_rad(-82.82), 0.0};
  ASSERT_TRUE(tr->start(ph, 0.0, x, deg_to_rad(-14.08), cfg));
  const double lat = 6.0;
  ResistorInput in_force{false, equilibrium_resistance(ph, x.theta_rad).res_u_ohm};
  for (int k = 0; k < 60; ++k) {
    const double t = 10.0 * k;
    const ControlOutput u = tr->step(ph, t, x, lat);
    EXPECT_DOUBLE_EQ(tr->applied_at_s(), t + lat);
    // The plant: the old command until t + lat, then the new one.
    TetherState xa = x;
    for (int i = 0; i < 6; ++i) xa = rk4_step(ph, t + i, xa, in_force, 1.0);
    EXPECT_NEAR(tr->predicted().theta_rad, xa.theta_rad, 1e-9) << k;
    EXPECT_NEAR(tr->predicted().rate_rad_s, xa.rate_rad_s, 1e-11) << k;
    for (int i = 0; i < 6; ++i) x = rk4_step(ph, t + i, x, in_force, 1.0);
    in_force = u.command;
    for (int i = 6; i < 10; ++i) x = rk4_step(ph, t + i, x, in_force, 1.0);
  }
  EXPECT_GT(std::fabs(x.theta_rad - deg_to_rad(-82.82)), deg_to_rad(1.0));  // it moved
}

TEST(MinTimeTracker, CompensatesTheCommandLatencyAndTheTenSecondHold) {
  // The rig in real time at x1800: a 10 s control period and each command reaching the plant
  // up to a period after its sample (the phase of the two loops). The law of the sample
  // instant applies the plan's switches up to 20 s late and saturates correcting the error;
  // predicting to the application time and tracking the hold's mean stays within 10 % of the
  // 1 s lockstep time, without saturation, at every latency of the period.
  const Physics ph = paper();
  MinTimeConfig held;
  held.hold_s = 10.0;
  const MinTimeConfig instant;  // hold_s = 0
  for (const PlanCase c : kCases) {
    const double from = deg_to_rad(c.from_deg), to = deg_to_rad(c.to_deg);
    MinTimeConfig lock = held;
    lock.hold_s = 1.0;
    const MinTimeManeuver ref = simulate_mintime_maneuver(ph, ph, from, to, lock, 3.0 * 3600.0, 1.0, nullptr);
    ASSERT_TRUE(ref.plan_ok && ref.result.settled);
    double worst_instant = 0.0;
    for (const double lat : {0.0, 3.0, 5.0, 7.0, 9.5}) {
      const LoopTiming rt{10.0, lat};
      const MinTimeManeuver a =
          simulate_mintime_maneuver(ph, ph, from, to, held, 3.0 * 3600.0, 1.0, nullptr, 0.0, rt);
      ASSERT_TRUE(a.plan_ok);
      EXPECT_TRUE(a.result.settled) << c.from_deg << " latency " << lat;
      EXPECT_LE(a.result.settle_time_s, 1.1 * ref.result.settle_time_s) << c.from_deg << " latency " << lat;
      EXPECT_EQ(a.result.saturated_s, 0.0) << c.from_deg << " latency " << lat;
      EXPECT_NEAR(a.result.final_theta_rad, to, deg_to_rad(1e-3));
      EXPECT_EQ(a.replans, 0u);
      const MinTimeManeuver b =
          simulate_mintime_maneuver(ph, ph, from, to, instant, 3.0 * 3600.0, 1.0, nullptr, 0.0, rt);
      worst_instant = std::max(worst_instant, b.result.settle_time_s / ref.result.settle_time_s);
      if (lat >= 7.0) {
        EXPECT_GT(b.result.saturated_s, 0.0) << c.from_deg;
      }
    }
    // Without the compensation the maneuvers that switch mid-way are more than 10 % slower.
    if (c.from_deg != -176.0) {
      EXPECT_GT(worst_instant, 1.1) << c.from_deg;
    }
  }
}

TEST(MinTimeTracker, HoldCompensationKeepsTheLockstepTimes) {
  // At a 1 s period without latency (lockstep, tether-sim) the compensated law flies the
  // same maneuvers as the law of the sample instant to within one step of settle time.
  const Physics ph = paper();
  MinTimeConfig held;
  held.hold_s = 1.0;
  for (const PlanCase c : kCases) {
    const double from = deg_to_rad(c.from_deg), to = deg_to_rad(c.to_deg);
    const auto a = simulate_mintime_maneuver(ph, ph, from, to, held, 3.0 * 3600.0, 1.0, nullptr);
    const auto b = simulate_mintime_maneuver(ph, ph, from, to, MinTimeConfig{}, 3.0 * 3600.0, 1.0, nullptr);
    ASSERT_TRUE(a.plan_ok && b.plan_ok);
    EXPECT_LE(std::fabs(a.result.settle_time_s - b.result.settle_time_s), 5.0) << c.from_deg;
    EXPECT_EQ(a.result.saturated_s, 0.0);
  }
}

TEST(LoopTiming, BadPeriodOrLatencyIsRejected) {
  const Physics ph = paper();
  const double from = deg_to_rad(-82.82), to = deg_to_rad(-14.08);
  for (const LoopTiming t : {LoopTiming{2.5, 0.0}, LoopTiming{-1.0, 0.0}, LoopTiming{10.0, -1.0},
                             LoopTiming{10.0, std::nan("")}}) {
    EXPECT_THROW(simulate_mintime_maneuver(ph, ph, from, to, MinTimeConfig{}, 3600.0, 1.0, nullptr, 0.0, t),
                 std::invalid_argument);
  }
}

}  // namespace
}  // namespace tether

namespace tether {
namespace {

// A tether tumbling through every angle at the given rate (start at -14.08 deg): the closed loop
// of the tracker at 10 s holds on the model. Returns the tracker's last state of interest.
struct TumbleRun {
  bool started = false;
  uint64_t detumbles = 0, plans = 0;
  double min_res_u_ohm = 1e300, max_res_u_ohm = -1e300;
  bool saturated = false;
  bool energy_rose_while_detumbling = false;
  double detumble_end_s = -1.0;
  TetherState end{};
};
TumbleRun fly_tumble(double rate_rad_s, double duration_s) {
  const Physics ph = paper();
  auto tr = std::make_unique<MinTimeTracker>();
  MinTimeConfig cfg;
  cfg.hold_s = 10.0;
  TumbleRun r;
  TetherState x{deg_to_rad(-14.08), rate_rad_s};
  r.started = tr->start(ph, 0.0, x, deg_to_rad(-14.08), cfg) || tr->detumbling();
  const double target = deg_to_rad(-14.08);
  const double g_f = tr->plan().g_final_S;
  double prev_e = detumble_energy(ph, 0.0, x, target, g_f);
  for (double t = 0.0; t < duration_s; t += 10.0) {
    const bool was = tr->detumbling();
    const ControlOutput u = tr->step(ph, t, x);
    r.min_res_u_ohm = std::min(r.min_res_u_ohm, u.command.res_u_ohm);
    r.max_res_u_ohm = std::max(r.max_res_u_ohm, u.command.res_u_ohm);
    r.saturated = r.saturated || u.saturation != Saturation::None;
    x = rk4_step(ph, t, x, u.command, 10.0);
    const double e = detumble_energy(ph, t + 10.0, x, target, g_f);
    if (was && tr->detumbling() && e > prev_e + 1e-9 * std::fabs(prev_e) + 1e-15) {
      r.energy_rose_while_detumbling = true;
    }
    if (was && !tr->detumbling() && r.detumble_end_s < 0.0) r.detumble_end_s = t;
    prev_e = e;
  }
  r.detumbles = tr->detumbles();
  r.plans = tr->plans();
  r.end = x;
  return r;
}

TEST(Plan, FromAMovingStartEndsAtRestOnTheTargetWithinTheBand) {
  // The starts a re-plan or a detumble hands the planner: moving, some of them fast, some
  // crossing -90 deg on the way.
  const Physics ph = paper();
  const double target = deg_to_rad(-14.08);
  struct Start {
    double theta_deg, rate_rad_s;
  };
  for (const Start s : {Start{-63.0, 1e-4}, Start{-40.0, 1e-5}, Start{-120.0, 2e-3}, Start{10.0, -1e-3},
                        Start{-176.8, 2e-3}}) {
    const Plan p = plan_min_time(ph, 0.0, TetherState{deg_to_rad(s.theta_deg), s.rate_rad_s}, target, 0.9);
    ASSERT_TRUE(p.ok) << s.theta_deg << " deg, " << s.rate_rad_s << " rad/s: " << p.reason;
    EXPECT_DOUBLE_EQ(p.samples.front().rate_rad_s, s.rate_rad_s);
    EXPECT_NEAR(wrap_angle_rad(p.samples.back().theta_rad - target), 0.0, 1e-5) << s.theta_deg;
    EXPECT_NEAR(p.samples.back().rate_rad_s, 0.0, 1e-7) << s.theta_deg;
    for (int i = 0; i < p.n_arcs; ++i) {
      const double g = p.arcs[static_cast<size_t>(i)].conductance_S;
      EXPECT_GE(g, p.bounds.g_lo_S * (1.0 - 1e-12));
      EXPECT_LE(g, p.bounds.g_hi_S * (1.0 + 1e-12));
    }
  }
}

TEST(MinTimeTracker, ATumbleNoPlanReachesIsDetumbledWithinTheBoundsThenPlannedToTheTarget) {
  const Physics ph = paper();
  // 5e-3 rad/s is 3.5 times the fastest rate of the three maneuvers' plans.
  const double rate = 5.0e-3;
  const Plan p = plan_min_time(ph, 0.0, TetherState{deg_to_rad(-14.08), rate}, deg_to_rad(-14.08), 0.9);
  ASSERT_FALSE(p.ok) << "the test needs a state no plan reaches";
  const TumbleRun r = fly_tumble(rate, 30000.0);
  std::printf("tumble at %.1e rad/s: detumbles %llu, detumbled by %.0f s, plans %llu, Res_u %.2f..%.1f "
              "Ohm, end %.4f deg, rate %.2e rad/s\n",
              rate, static_cast<unsigned long long>(r.detumbles), r.detumble_end_s,
              static_cast<unsigned long long>(r.plans), r.min_res_u_ohm, r.max_res_u_ohm,
              rad_to_deg(r.end.theta_rad), r.end.rate_rad_s);
  EXPECT_TRUE(r.started);
  EXPECT_EQ(r.detumbles, 1u);
  EXPECT_FALSE(r.energy_rose_while_detumbling) << "every detumble hold takes energy out";
  EXPECT_GT(r.detumble_end_s, 0.0) << "a plan was found after the detumble";
  EXPECT_GE(r.plans, 1u);
  EXPECT_GE(r.min_res_u_ohm, 0.0);
  EXPECT_LE(r.max_res_u_ohm, ph.params().actuator.res_u_max_ohm);
  EXPECT_FALSE(r.saturated);
  EXPECT_NEAR(rad_to_deg(wrap_angle_rad(r.end.theta_rad)), -14.08, 0.1);
  EXPECT_LT(std::fabs(r.end.rate_rad_s), 1e-6);
}

TEST(DetumbleLaw, TakesEnergyOutOverTheHoldAndStaysInTheActuatorRange) {
  const Physics ph = paper();
  const PlanBounds b = plan_bounds(ph, 0.9);
  const double rmax = ph.params().actuator.res_u_max_ohm;
  const double target = deg_to_rad(-14.08);
  const double g_f = 1.0 / (equilibrium_resistance(ph, target).res_u_ohm + ph.derived().res_i_ohm);
  EXPECT_NEAR(detumble_energy(ph, 0.0, TetherState{target, 0.0}, target, g_f), 0.0, 1e-18);
  int lower = 0, n = 0;
  for (double th_deg = -179.0; th_deg <= 179.0; th_deg += 7.0) {
    for (const double rate : {-3e-3, -2e-4, 2e-4, 3e-3}) {
      const TetherState x{deg_to_rad(th_deg), rate};
      const ControlOutput u = detumble_law(ph, 0.0, x, b, target, g_f, 10.0);
      ASSERT_GE(u.command.res_u_ohm, 0.0);
      ASSERT_LE(u.command.res_u_ohm, rmax);
      ASSERT_FALSE(u.command.open_circuit);
      // The chosen hold ends with no more energy than either edge of the actuator range.
      const auto after = [&](double res_u) {
        const TetherState y = rk4_step(ph, 0.0, x, ResistorInput{false, res_u}, 10.0);
        return detumble_energy(ph, 10.0, y, target, g_f);
      };
      const double e = after(u.command.res_u_ohm);
      EXPECT_LE(e, after(0.0) + 1e-15);
      EXPECT_LE(e, after(rmax) + 1e-15);
      lower += e < detumble_energy(ph, 0.0, x, target, g_f) ? 1 : 0;
      ++n;
    }
  }
  EXPECT_GE(lower, n * 9 / 10) << "energy falls over the hold almost everywhere (not where b = 0)";
}

}  // namespace
}  // namespace tether

namespace tether {
namespace {

// The tracker's tuning rows of the params table (controller.track_detumble_energy_rad2_s2,
// track_detumble_drift_deg, track_scale_window_s): each is read from the model's params at
// start() and changes what the tracker does.
Physics paper_with(void (*set)(ControllerParams&)) {
  Params p;
  set(p.controller);
  return model_physics(p);
}

TEST(MinTimeTrackerParams, DetumbleEnergyDecidesWhichUnreachableStateDetumbles) {
  EXPECT_DOUBLE_EQ(Params{}.controller.track_detumble_energy_rad2_s2, 5e-9) << "(1e-4 rad/s)^2 / 2";
  // A tumble at 5e-3 rad/s (no plan reaches the target): E_f is about 1.25e-5 (rad/s)^2.
  const TetherState x{deg_to_rad(-14.08), 5.0e-3};
  const double target = deg_to_rad(-14.08);
  const Physics def = paper();
  const Physics high = paper_with([](ControllerParams& c) { c.track_detumble_energy_rad2_s2 = 1e-4; });
  auto a = std::make_unique<MinTimeTracker>();
  auto b = std::make_unique<MinTimeTracker>();
  EXPECT_FALSE(a->start(def, 0.0, x, target, MinTimeConfig{}));
  EXPECT_FALSE(b->start(high, 0.0, x, target, MinTimeConfig{}));
  EXPECT_TRUE(a->detumbling());
  EXPECT_EQ(a->detumbles(), 1u);
  EXPECT_FALSE(b->detumbling()) << "below the energy set: the caller's fallback";
  EXPECT_EQ(b->detumbles(), 0u);
}

TEST(MinTimeTrackerParams, DetumbleDriftDecidesWhetherAFailedRePlanDropsThePlan) {
  EXPECT_EQ(Params{}.controller.track_detumble_drift_deg, 10.0);
  // 5 deg off the plan at 600 s with a rate no plan brakes: the re-plan fails. Within the
  // default 10 deg the old plan is kept; with 2 deg it is dropped and the tracker detumbles.
  const Physics def = paper();
  const Physics tight = paper_with([](ControllerParams& c) { c.track_detumble_drift_deg = 2.0; });
  for (const Physics* ph : {&def, &tight}) {
    auto tr = std::make_unique<MinTimeTracker>();
    ASSERT_TRUE(tr->start(*ph, 0.0, TetherState{deg_to_rad(-82.82), 0.0}, deg_to_rad(-14.08),
                          MinTimeConfig{}));
    const PlanPoint q = plan_point(*ph, tr->plan(), 600.0);
    tr->step(*ph, 600.0, TetherState{q.theta_rad + deg_to_rad(5.0), 5.0e-3});
    EXPECT_EQ(tr->failures(), 1u) << "the re-plan from there does not exist";
    EXPECT_EQ(tr->has_plan(), ph == &def);
    EXPECT_EQ(tr->detumbles(), ph == &def ? 0u : 1u);
  }
}

TEST(MinTimeTrackerParams, ScaleWindowIsTheTimeBeforeTheFirstEstimate) {
  EXPECT_EQ(Params{}.controller.track_scale_window_s, 60.0);
  // A 10 % weaker true dipole (k = 0.81): found within 300 s with the default 60-s window, not
  // yet with a 600-s one (the estimate stays 1 until a window of samples is in), then found.
  Params pt;
  pt.field.dipole_moment_A_m2 *= 0.9;
  const Physics truth{pt};
  const Physics def = paper();
  const Physics slow = paper_with([](ControllerParams& c) { c.track_scale_window_s = 600.0; });
  for (const Physics* model : {&def, &slow}) {
    auto tr = std::make_unique<MinTimeTracker>();
    MinTimeConfig cfg;
    cfg.scale_tol = 0.5;  // estimate, do not act
    TetherState x{deg_to_rad(-165.93), 0.0};
    ASSERT_TRUE(tr->start(*model, 0.0, x, deg_to_rad(-14.08), cfg));
    for (int k = 0; k < 900; ++k) {
      if (k == 300) {
        if (model == &def) {
          EXPECT_NEAR(tr->ed_scale_estimate(), 0.81, 1e-3);
        } else {
          EXPECT_EQ(tr->ed_scale_estimate(), 1.0) << "no window of samples yet";
        }
      }
      const ControlOutput u = tr->step(*model, k, x);
      x = rk4_step(truth, k, x, u.command, 1.0);
    }
    EXPECT_NEAR(tr->ed_scale_estimate(), 0.81, 0.01) << "window " << model->params().controller.track_scale_window_s;
  }
}

}  // namespace
}  // namespace tether
