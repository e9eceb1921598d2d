// The planner's optional objectives: minimum energy, time-energy weighted, and the resistor's
// power limit, for rest-to-rest maneuvers between equilibria (offline: tether-sim plan).
//
// Problem (direct single shooting, a nonlinear program). The conductance G(t) is piecewise
// constant on kOptSegments equal segments of a free duration T, each G_i in the plan's band
// [G_lo, G_hi] (plan_bounds, common/plan.hpp). With x(t) from Eq. 9 (fixed-step RK4, steps of at
// most kPlanArcStepS),
//   minimize    J = T                       (objective time: only with a power limit)
//               J = E                       (objective energy)
//               J = T + W E                 (objective weighted, W >= 0 in s/J)
//   subject to  theta(T) = target, theta_dot(T) = 0                    (rest on the target)
//               T_lo <= T <= kOptTimeFactor * T_min                      (T_lo = T_min / 2)
//               P_res(t_k) = I^2 Res_u <= P_max at every RK4 node        (optional power limit)
// E = integral of I^2 (Res_u + Res_i) dt, the energy the circuit dissipates (Plan::energy_J);
// P_res is the power in the controllable resistor (the resistor bank), the quantity a power
// rating limits. The bang-bang minimum-time plan (plan_min_time) sampled on the segments is the
// starting point, and T_min its duration; the time bound keeps the minimum-energy problem
// bounded (a slower maneuver can always coast longer). Solved with NLopt's SLSQP
// (NLOPT_LD_SLSQP; Kraft, "A software package for sequential quadratic programming", DFVLR-FB
// 88-28, 1988) on forward-difference gradients. SLSQP is a local method: the result is a local
// optimum near the bang-bang start, and ok only when the terminal miss is below kOptMissRad /
// kOptMissRateRadS and the power limit holds on the re-integrated trajectory.
//
// Contracts: a pure function of its arguments (no clock, no I/O); it allocates (the NLP's work
// arrays), so it is for offline use, not for the control loop. A request without a minimum-time
// plan returns that plan's reason.
#pragma once

#include <array>
#include <functional>

#include "common/plan.hpp"

namespace tether {

inline constexpr int kOptSegments = 32;
inline constexpr double kOptTimeFactor = 2.0;
inline constexpr double kOptMissRad = 1e-5;
inline constexpr double kOptMissRateRadS = 1e-7;

enum class PlanObjective { Time, Energy, Weighted };
const char* to_string(PlanObjective o);  // "time", "energy", "weighted"

struct OptRequest {
  PlanObjective objective = PlanObjective::Time;
  double weight_s_per_J = 0.0;  // W of the weighted objective
  double power_limit_W = 0.0;   // 0 = none
  double authority = 0.9;
};

struct OptPlan {
  bool ok = false;
  const char* reason = "";
  PlanBounds bounds{};
  double duration_s = 0.0;
  std::array<double, kOptSegments> conductance_S{};
  double energy_J = 0.0;
  double max_res_power_W = 0.0;  // largest I^2 Res_u along the plan
  double objective = 0.0;        // J at the solution
  TetherState end{};
  double min_time_s = 0.0;       // the bang-bang minimum-time plan it started from
  double min_time_energy_J = 0.0;
  int evaluations = 0;           // trajectory integrations
};

OptPlan plan_optimal(const Physics& ph, const TetherState& start, double target_rad,
                     const OptRequest& req);

// The trajectory of an OptPlan at tau (0 <= tau <= duration): state and the conductance flown.
struct OptSample {
  double t_s;
  TetherState x;
  double conductance_S;
  double res_power_W;
};
// Calls f for every RK4 node of the plan, from the start to the end.
void plan_opt_nodes(const Physics& ph, const OptPlan& p, const TetherState& start,
                    const std::function<void(const OptSample&)>& f);

}  // namespace tether
