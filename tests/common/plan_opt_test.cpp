// The planner's optional objectives: energy, time-energy weighted, the resistor's power limit
// (common/plan_opt.hpp).
#include "common/plan_opt.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace tether {
namespace {

Physics paper_physics() { return model_physics(Params{}); }

OptPlan solve(const Physics& ph, double from_deg, double to_deg, PlanObjective o, double w = 0.0,
              double p_max = 0.0) {
  OptRequest r;
  r.objective = o;
  r.weight_s_per_J = w;
  r.power_limit_W = p_max;
  return plan_optimal(ph, TetherState{deg_to_rad(from_deg), 0.0}, deg_to_rad(to_deg), r);
}

void expect_rest_on_target_inside_the_band(const OptPlan& p, double to_deg) {
  ASSERT_TRUE(p.ok) << p.reason;
  EXPECT_NEAR(p.end.theta_rad, deg_to_rad(to_deg), kOptMissRad);
  EXPECT_NEAR(p.end.rate_rad_s, 0.0, kOptMissRateRadS);
  for (double g : p.conductance_S) {
    EXPECT_GE(g, p.bounds.g_lo_S * (1.0 - 1e-12));
    EXPECT_LE(g, p.bounds.g_hi_S * (1.0 + 1e-12));
  }
  EXPECT_LE(p.duration_s, kOptTimeFactor * p.min_time_s * (1.0 + 1e-12));
}

TEST(PlanOptimal, EnergyPlanUsesNoMoreEnergyAndTakesNoLessTimeThanTheTimePlan) {
  // The same discretisation, two objectives. -165.93 -> -14.08 trades time for energy; on the
  // other two maneuvers the bang-bang plan is also where the energy optimum stops.
  const Physics ph = paper_physics();
  const double cases[][2] = {{-82.82, -14.08}, {-176.0, -100.0}, {-165.93, -14.08}};
  for (const auto& c : cases) {
    const OptPlan t = solve(ph, c[0], c[1], PlanObjective::Time);
    const OptPlan e = solve(ph, c[0], c[1], PlanObjective::Energy);
    expect_rest_on_target_inside_the_band(t, c[1]);
    expect_rest_on_target_inside_the_band(e, c[1]);
    EXPECT_LE(e.energy_J, t.energy_J * (1.0 + 1e-9)) << c[0];
    EXPECT_GE(e.duration_s, t.duration_s * (1.0 - 1e-9)) << c[0];
    // The time plan is the bang-bang one on the segment grid: at most one segment slower.
    EXPECT_GE(t.duration_s, t.min_time_s * (1.0 - 1e-9)) << c[0];
    EXPECT_LE(t.duration_s, t.min_time_s * (1.0 + 2.0 / kOptSegments)) << c[0];
  }
  const OptPlan t = solve(ph, -165.93, -14.08, PlanObjective::Time);
  const OptPlan e = solve(ph, -165.93, -14.08, PlanObjective::Energy);
  EXPECT_LT(e.energy_J, 0.7 * t.energy_J);
  EXPECT_GT(e.duration_s, 1.5 * t.duration_s);
}

TEST(PlanOptimal, AWeightedPlanLiesBetweenTheTimeAndTheEnergyPlans) {
  const Physics ph = paper_physics();
  const OptPlan t = solve(ph, -165.93, -14.08, PlanObjective::Time);
  const OptPlan e = solve(ph, -165.93, -14.08, PlanObjective::Energy);
  const OptPlan w = solve(ph, -165.93, -14.08, PlanObjective::Weighted, 1e-3);
  expect_rest_on_target_inside_the_band(w, -14.08);
  EXPECT_GT(w.duration_s, t.duration_s);
  EXPECT_LT(w.duration_s, e.duration_s);
  EXPECT_LT(w.energy_J, t.energy_J);
  EXPECT_GT(w.energy_J, e.energy_J);
  // It minimises its own objective better than either extreme does.
  const auto j = [](const OptPlan& p) { return p.duration_s + 1e-3 * p.energy_J; };
  EXPECT_LE(j(w), j(t));
  EXPECT_LE(j(w), j(e));
}

TEST(PlanOptimal, ThePowerLimitHoldsAlongThePlan) {
  // -176 -> -100: the minimum-time plan puts up to 2.15 kW into the resistor; limited to 1 kW
  // the plan is slower, and every RK4 node of the re-integrated trajectory keeps I^2 Res_u <= 1 kW.
  const Physics ph = paper_physics();
  const OptPlan free_plan = solve(ph, -176.0, -100.0, PlanObjective::Time);
  const OptPlan lim = solve(ph, -176.0, -100.0, PlanObjective::Time, 0.0, 1000.0);
  expect_rest_on_target_inside_the_band(free_plan, -100.0);
  expect_rest_on_target_inside_the_band(lim, -100.0);
  EXPECT_GT(free_plan.max_res_power_W, 1500.0);
  EXPECT_LE(lim.max_res_power_W, 1000.0 * (1.0 + 1e-4));
  EXPECT_GT(lim.duration_s, free_plan.duration_s);
  int nodes = 0;
  double p_max = 0.0;
  TetherState last{};
  plan_opt_nodes(ph, lim, TetherState{deg_to_rad(-176.0), 0.0}, [&](const OptSample& n) {
    ++nodes;
    p_max = std::max(p_max, n.res_power_W);
    last = n.x;
  });
  EXPECT_GT(nodes, kOptSegments);
  EXPECT_LE(p_max, 1000.0 * (1.0 + 1e-4));
  EXPECT_NEAR(last.theta_rad, lim.end.theta_rad, 1e-12);
}

TEST(PlanOptimal, NoPlanForATargetThatIsNotAnEquilibrium) {
  const OptPlan p = solve(paper_physics(), -82.82, 0.0, PlanObjective::Energy);
  EXPECT_FALSE(p.ok);
  EXPECT_NE(std::string(p.reason), "");
}

}  // namespace
}  // namespace tether
