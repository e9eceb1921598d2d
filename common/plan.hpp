// Minimum-time rest-to-rest maneuvers between equilibria, and the law that tracks them.
//
// Problem. Eq. 9 per unit inertia is affine in the total conductance G = 1/(Res_u + Res_i):
//   theta2ddot = f(theta2, t) + b(theta2, theta2dot, t) G,
//   b = -(3 B^2 L / 2 m_c) [ r theta1dot cos(theta2) - rdot sin(theta2) + L/2 (theta1dot + theta2dot) ]
// (on a circle f = -3 omega^2 sin cos; Eq. 10). The only control is G in the actuator's range
// [G_act_lo, G_act_hi] = [1/(res_u_max + Res_i), 1/Res_i]; the plan may use the band
//   [G_lo, G_hi] = centre -/+ authority * (G_act_hi - G_act_lo) / 2,   authority in (0, 1],
// so that the tracking feedback keeps (1 - authority)/2 of the range on each side.
// Minimize T subject to x(0) = start, x(T) = (target, 0), target a stable equilibrium of
// Eq. 11 (it stays at rest afterwards with the equilibrium conductance G_f).
//
// Method (Pontryagin: H linear in G, so the optimum is bang-bang between G_lo and G_hi away from
// singular arcs; cf. Bryson & Ho, "Applied Optimal Control", 1975, Sec. 3.9). Switching-time
// parametrization solved by shooting with Boost's root finders:
//  - an arc is integrated with fixed-step RK4 (rk4_step, common/physics.hpp), ceil(tau/10 s)
//    equal steps, so every end state is a smooth function of the arc durations;
//  - the LAST arc runs to its first turning point (theta2dot = 0, refined with TOMS 748), where
//    the tether is at rest; it must be at the target;
//  - two arcs (Ga then Gb): the switch time s is scanned on a grid and every sign change of
//    theta_turn(s) - target is refined with TOMS 748 (boost::math::tools::toms748_solve); the
//    fastest root wins. With Ga = G_lo, Gb = G_hi this is "coast and brake";
//  - three arcs (Ga, Gb, Ga): T3(s1) = s1 + T2(x(s1)) minimized over the first switch s1 (grid,
//    then boost::math::tools::brent_find_minima around the best grid point);
//  - the plan is the fastest of the structures {lo,hi}, {hi,lo}, {lo,hi,lo}, {hi,lo,hi} (a single
//    arc is the s = 0 end of a two-arc scan), with the terminal miss below 1e-6 rad.
// plan_coast_brake() solves only the two-arc structures: the reference the minimum is compared with.
//
// Contracts: pure functions of their arguments (time t0_s is an argument; no clock, no I/O).
// A plan that cannot exist (start or target not finite, target not a stable equilibrium with a
// resistance in [0, res_u_max], no structure reaching the target within kPlanHorizonS) has
// ok = false and a one-line reason. A Plan has fixed size (no heap): the controller holds one.
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include "common/control.hpp"
#include "common/physics.hpp"
#include "common/simulate.hpp"

namespace tether {

inline constexpr int kMaxPlanArcs = 3;
inline constexpr int kPlanSamples = 1024;      // trajectory samples over the plan (plus the end)
inline constexpr double kPlanHorizonS = 6.0 * 3600.0;  // longest maneuver searched
inline constexpr double kPlanArcStepS = 10.0;  // RK4 step of the planner

struct PlanBounds {
  double g_act_lo_S, g_act_hi_S;  // actuator: Res_u = res_u_max and Res_u = 0
  double g_lo_S, g_hi_S;          // the band the plan uses
};
// authority outside (0, 1] is a programmer error (std::invalid_argument).
PlanBounds plan_bounds(const Physics& ph, double authority);
inline double res_u_of_conductance(const Physics& ph, double g_S) {
  return 1.0 / g_S - ph.derived().res_i_ohm;
}

struct PlanArc {
  double conductance_S = 0.0;
  double duration_s = 0.0;
};

struct Plan {
  bool ok = false;
  const char* reason = "";
  double t0_s = 0.0;            // plan time origin (orbit time of the start)
  TetherState start{};
  double target_rad = 0.0;
  double g_final_S = 0.0;       // equilibrium conductance of the target
  double res_u_final_ohm = 0.0;
  PlanBounds bounds{};
  double authority = 1.0;
  int n_arcs = 0;
  std::array<PlanArc, kMaxPlanArcs> arcs{};
  double duration_s = 0.0;      // sum of the arc durations
  TetherState end{};            // integrated end state (rate 0 by construction)
  double energy_J = 0.0;        // I^2 Res dissipated along the plan
  double sample_dt_s = 0.0;
  std::array<TetherState, kPlanSamples + 1> samples{};  // x(k * sample_dt_s), k = 0..kPlanSamples
};

// The same plan computed in slices, for a control loop that must bound its work per cycle:
// begin() validates the request (no integration); each step() does one slice (one switching
// structure, then the sampling of the best: kPlanSlices slices at most, each one structure's
// shooting) and returns true when plan() is final (ok or not). Deterministic: the result equals
// plan_min_time / plan_coast_brake with the same arguments. No heap.
inline constexpr int kPlanSlices = 5;
class PlanJob {
 public:
  void begin(const Physics& ph, double t0_s, const TetherState& start, double target_rad,
             double authority, bool three_arcs = true);
  bool step(const Physics& ph);
  bool done() const { return stage_ >= kDoneStage; }
  const Plan& plan() const { return plan_; }
  // done(), not ok, and the request was valid: no structure reaches the target from the start.
  bool unreachable() const { return unreachable_; }

 private:
  static constexpr int kDoneStage = kPlanSlices;
  Plan plan_{};
  bool unreachable_ = false;
  bool three_ = true;
  int stage_ = kDoneStage;
  int best_n_ = 0;
  std::array<PlanArc, kMaxPlanArcs> best_arcs_{};
  double best_total_s_ = 0.0;
};

Plan plan_min_time(const Physics& ph, double t0_s, const TetherState& start, double target_rad,
                   double authority);
Plan plan_coast_brake(const Physics& ph, double t0_s, const TetherState& start, double target_rad,
                      double authority);

// "low-high", "high-low-high", ...: the switching structure (low = G_lo, high = G_hi).
const char* plan_structure(const Plan& plan);

// The plan at tau = t - t0 (>= 0): state (linear interpolation of the samples), planned
// conductance (exact arc boundaries) and acceleration f + b G at the planned state. Beyond the
// end: the target at rest with G_f. Constant time, no heap.
struct PlanPoint {
  double theta_rad, rate_rad_s, accel_rad_s2, conductance_S;
};
PlanPoint plan_point(const Physics& ph, const Plan& plan, double tau_s);

// The mean planned conductance over [tau0_s, tau1_s] (plan time, tau1_s > tau0_s; before 0 the
// first arc, beyond the end G_f), exact at the arc boundaries: the one value a command held over
// that interval must take to give the plan's impulse (the dynamics are affine in G).
double plan_mean_conductance(const Plan& plan, double tau0_s, double tau1_s);

// ----- the tracking law ----------------------------------------------------------------------
//
// Feedforward of the planned conductance plus feedback on the state error
// e = wrap(theta - theta_p), e' = rate - rate_p, a regularized feedback linearization:
//   a_des = accel_p - 2 zeta_t wn_t e' - wn_t^2 e
//   G = G_p + b (a_des - f - b G_p) / (b^2 + beta^2),  beta = kRegularization * |b_ref|
// (f, b at the sensed state; b_ref = b at rest at 0 deg). Where |b| >> beta this is the exact
// linearization (closed loop e'' + 2 zeta_t wn_t e' + wn_t^2 e = 0); where b -> 0 (theta2 near
// -90 deg, where the torque cannot act) the feedback fades to the feedforward: G is bounded,
// no pole. G is limited to the actuator range [G_act_lo, G_act_hi], so Res_u stays in
// [0, res_u_max]; hitting a limit is reported as saturation (Low: G at G_act_hi, Res_u = 0;
// High: G at G_act_lo, Res_u = res_u_max). terms: term1 = G_p, term2 = G - G_p, term3 = e,
// term4 = e'.
//
// Integral action (wi_rad_s > 0, against a truth that differs from the model: without it the
// model's equilibrium conductance leaves a steady error): with the integral of the angle error
// z = int e dt (kept by the caller: MinTimeTracker),
//   a_des = accel_p - (2 zeta_t wn_t + wi) e' - (wn_t^2 + 2 zeta_t wn_t wi) e - wn_t^2 wi z,
// the exact linearization's closed loop is (s^2 + 2 zeta_t wn_t s + wn_t^2)(s + wi) e = 0 plus
// the mismatch, which the integral cancels at rest. Anti-windup (conditional integration) is the
// caller's: integrate only while the command is not saturated and the feedback is not faded
// (b^2 / (b^2 + beta^2) >= 1/2), and the term wn_t^2 wi z is limited to kIntegralShare of the
// acceleration the band [G_act_lo, G_act_hi] can give at b_ref. wi_rad_s = 0: the PD law above.
inline constexpr double kRegularization = 0.1;
inline constexpr double kIntegralShare = 0.2;
struct TrackingGains {  // defaults: controller.track_wn_rad_s, track_wi_rad_s
  double wn_rad_s = 5.0e-3;
  double zeta = 1.0;
  double wi_rad_s = 5.0e-3;
};
ControlOutput tracking_law(const Physics& ph, double t_s, const TetherState& sensed,
                           const PlanPoint& ref, const PlanBounds& bounds,
                           const TrackingGains& g, double e_int_rad_s = 0.0);
// The feedback's weight b^2 / (b^2 + beta^2) at the sensed state (1: exact linearization,
// 0: faded to the feedforward), and the limit of |wn^2 wi z| (rad/s^2).
double tracking_feedback_weight(const Physics& ph, double t_s, const TetherState& sensed,
                                const PlanBounds& bounds);
double tracking_integral_limit(const Physics& ph, double t_s, const PlanBounds& bounds);

// Detumble (a state no plan reaches: a tether left swinging or tumbling, e.g. by a setpoint held
// through an outage longer than the maneuver). With the target's equilibrium conductance G_f,
// the energy about the target
//   E_f = theta2dot^2 / 2 + V_f(theta2),   V_f(theta2) = -int_target^theta2 (f + b0 G_f) ds
// (b0 = b at rest; the integral over the wrapped angle, Simpson's rule, 16 intervals) is zero at
// rest on the target and, on a circular orbit (f and b0 depend on theta2 only), along Eq. 9
//   dE_f/dt = theta2dot (b G - b0 G_f) = theta2dot b (G - G_f) + b1 theta2dot^2 G_f,
// b1 = db/dtheta2dot < 0 (natural damping). Bang-bang on the sign of theta2dot b (G_act_hi, the
// brake, where theta2dot b < 0, else G_act_lo) therefore takes energy out as fast as the
// actuator allows, never outside [0, res_u_max] (no clamp, no pole; where b = 0, theta2 near
// -90 deg, nothing can be taken out). For a command held hold_s (0: kPlanArcStepS) the law
// picks, of G_act_lo and G_act_hi, the one whose RK4 hold ends with the lower E_f (the sign
// rule evaluated over the hold, not at its start: a swing that turns inside the hold is not
// pushed back). terms: term1 = G, term2 = E_f at the end of the hold, term3 = theta2dot,
// term4 = E_f now ((rad/s)^2).
double detumble_energy(const Physics& ph, double t_s, const TetherState& x, double target_rad,
                       double g_final_S);
ControlOutput detumble_law(const Physics& ph, double t_s, const TetherState& x,
                           const PlanBounds& bounds, double target_rad, double g_final_S,
                           double hold_s);

// The minimum-time law as a small stateful object: plan at start(), then per cycle the tracking
// law about the plan. Re-plans from the sensed state (not necessarily at rest) when the angle
// error exceeds replan_rad; a failed re-plan keeps the old plan and is retried after
// kReplanRetryS. A failed first plan is retried by the caller (start() again).
//
// Planning (cfg.sliced = false): start() and a re-plan compute the whole plan at once (one
// planner run, a few ms). Sliced (cfg.sliced = true, the controller's mode): start() and a
// re-plan only begin a PlanJob; each step() runs one slice (kPlanSlices cycles per plan), so
// the work per cycle is bounded by one switching structure's shooting. While the first plan is
// computed the tracker holds: the equilibrium resistance of the start angle when the start is at
// rest and that equilibrium is in the actuator range (the tether stays at rest), else the
// target's equilibrium resistance. A first plan from rest on a circular orbit (Eq. 9 does not
// depend on t) starts when it is ready (its t0 is moved to that step: the held tether is still
// at its start state); otherwise a plan keeps the time of its request and the feedback takes
// up the cycles it took. During a re-plan the old plan is flown. Deterministic: same inputs,
// same outputs, however long a slice takes.
//
// Detumble phase: when a plan from the (predicted) state does not exist (a first plan, or a
// re-plan after a drift of more than the detumble drift: the old plan is then dropped, flying it
// from so far off only saturates), the tracker flies detumble_law (above) and plans again from
// the state of that time every kReplanRetryS until a plan exists (detumbling() meanwhile; during
// the planner's slices it keeps detumbling), then tracks that plan. A request that fails its
// validation (target not a stable equilibrium) never detumbles: start() returns false. Only a
// state whose energy about the target E_f (detumble_energy) is at least the detumble energy
// detumbles: a state nearer the target that no plan reaches (a tiny maneuver) keeps the
// caller's fallback, and a detumble that has brought E_f below half of it without a plan ends.
// Both are rows of the params table, read from model.params() at start():
// controller.track_detumble_drift_deg (default 10 deg) and
// controller.track_detumble_energy_rad2_s2 (default 5e-9 (rad/s)^2: the energy of 1e-4 rad/s on
// the target, 0.1 of the plans' peak rates, or of a swing of about 3.6 deg about it, stiffness
// 2.49e-6 s^-2 at -14.08 deg).
//
// Model correction (scale_tol > 0): a truth whose electrodynamic torque differs from the model's
// (a longer or more resistive tether, a weaker field, the corotating plasma, a tip mass) makes
// a plan that uses 95 % of the conductance range untrackable: on the high arcs the feedback
// saturates, and where the plan crosses -90 deg it cannot act at all, so the error grows on the
// way and the brake comes too late. The tracker therefore estimates the scale k of the ED term
// the truth shows, theta2ddot = f + k b G (f, b of the model), by exponentially weighted least
// squares over consecutive samples:
//   y = (rate_k - rate_{k-1}) / dt - f(x_mid),  u = b(x_mid) G_{k-1},
//   S_uy <- (1 - w) S_uy + w u y,  S_uu <- (1 - w) S_uu + w u^2,  w = dt / window,
//   k_hat = S_uy / S_uu,
// using only intervals whose command was steady (|G_{k-1} - G_{k-2}| <= kScaleSteadyFrac G_{k-1}: a
// command delayed on the bus then changes nothing) and whose ED term is large (|u| >=
// kScaleMinShare |b_ref| G_act_hi: not near -90 deg, not on a low arc; window =
// controller.track_scale_window_s, default 60 s, read from model.params() at start()). Once a
// window of such samples are in and |k_hat - k| > scale_tol k (k the scale in use, 1 at start()),
// it re-plans from the sensed state for the corrected model (the model's dipole moment times
// sqrt(k_hat): the ED terms scale with B^2, f does not change), and the law uses that model from
// then on (f, b, the feedforward and the target's equilibrium conductance). A corrected plan that
// does not exist keeps the old plan and model. With model = truth k_hat stays within a fraction of
// a percent of 1, so the nominal maneuvers never correct (bit-identical results).
// start() forgets the estimate.
//
// A longer or more resistive tether is not a pure scale: its internal resistance is Res_i + d,
// so the truth's ED term is k b G / (1 + d G) (G the model's conductance; the short circuit
// loses 9 % of its current with a 10 % longer tether, 545 Ohm only 0.7 %), and the one-parameter
// k_hat swung between the two regimes near the target (about 0.92 on a brake, 0.99 on the
// equilibrium hold: 6 corrections, each re-planning a small maneuver). The tracker therefore also
// fits, over the same samples and window, the two-regressor model y = a1 u + a2 u G (the first
// order of k u / (1 + d G) in d G), k_hat = a1, d_hat = -a2 / a1, whenever the window's commands
// span enough conductances for it (1 - rho^2 >= kScaleCond, rho the correlation of u and u G);
// otherwise d_hat stays at the d in use and k_hat is the one-parameter fit of y = k u / (1 + d G).
// It corrects when k/(1 + d G) differs from the one in use by more than scale_tol at either edge
// of the plan's band, with the corrected model's dipole moment times sqrt(k_hat) and its tether
// resistivity times (Res_i + d_hat) / Res_i (estimates outside kScaleMin..kScaleMax: ignored).
// With d = 0 throughout this is the one-parameter correction above.
//
// Sampled-data compensation (hold_s > 0, the control period: what tether-fw, tether-sim and the
// rig use). The command computed from the sample of time t_s does not act at t_s: it reaches
// the resistor latency_s later (step()'s argument: the sample's age when the command goes out;
// 0 in lockstep and offline, where the plant applies it at the sample's instant; in real time
// at x1800 and a 10 s period anything up to a period, depending on the phase of the two
// processes' loops, and more when one of them stalls), and is then held for hold_s (zero-order
// hold) until the next one. The law of the sample instant (hold_s = 0) applies the plan's
// switch up to latency_s + hold_s late and corrects errors that have grown meanwhile, so it
// saturates around the switches and ends off the target. With hold_s > 0, step()
//   1. predicts the state at the application time t_a = t_s + latency_s with the law's model
//      (RK4, steps <= kPlanArcStepS), through the commands already sent, each from the time
//      it was applied (a command not yet applied at t_s included; before the first one the
//      tracker's hold resistance);
//   2. takes as feedforward the mean planned conductance over the hold [t_a, t_a + hold_s]
//      (plan_mean_conductance: a switch inside the hold becomes the mix that gives the same
//      impulse, not a switch a period late);
//   3. evaluates tracking_law at the hold's midpoint t_m = t_a + hold_s / 2: the state
//      predicted there under that feedforward against the plan's state at t_m, whose
//      acceleration is f + b G_mean (the achieved acceleration over the hold is the midpoint's
//      to second order in hold_s);
//   4. checks the drift, and re-plans, from the predicted state at t_a; a first plan that
//      starts when it is ready starts at t_a.
// latency_s is limited to [0, kMaxLatencyHolds * hold_s] (NaN: 0); hold_s = 0 ignores it.
//
// Angle-error filter (error_filter_s = tau > 0). The law acts on the angle error about the plan
// at the sample, e = wrap(theta - theta_p(t_s)), through a first-order low-pass,
//   e_f <- e_f + dt / (tau + dt) (e - e_f),   e_f = e at the first step on each plan,
// (the rate error is not filtered) and predicts from (theta_p + e_f, rate). Why: the state
// estimate's angle (firmware/estimator.hpp) swings from sample to sample after a switch whose
// instant it does not know (real time), by up to 0.16 deg on -82.82 -> -14.08 at a 10 s period
// (its bias state takes it up); near -90 deg the band's margin corrects only about 0.06 deg, so
// the unfiltered law asked for a conductance below 0 (saturated). Since the controller predicts
// the switch at the plant step where the command arrived (firmware/controller.hpp
// command_switch, where tether-fw knows the command's departure) the swing is gone there and the
// unfiltered law no longer saturates (tests/firmware/controller_mintime_test.cpp); the filter
// stays for the switches whose instant is unknown. tau = 20 s = 0.1 / wn_t: a
// phase lag of atan(0.1) = 5.7 deg at the tracking natural frequency, a gain of 0.2 at the
// Nyquist frequency of a 10 s loop (0.024 at 1 s: lockstep and tether-sim change by < 0.1 %).
// The scale estimator is unchanged (its steady-command test already skips the intervals in
// which a delayed command changed).
inline constexpr double kErrorFilterS = 20.0;
struct MinTimeConfig {
  double authority = 0.9;
  TrackingGains gains{};
  double replan_rad = 2.0 * 3.14159265358979323846 / 180.0;
  bool sliced = false;
  double scale_tol = 0.03;  // controller.track_scale_tol; 0 = no model correction
  double hold_s = 0.0;      // control period (controller.track_hold_comp = 1); 0 = the law of the sample instant
  double error_filter_s = kErrorFilterS;  // controller.track_error_filter_s; 0 = unfiltered
};
// The minimum-time law's configuration from the parameters: authority = plan_authority, gains
// track_wn_rad_s / track_wi_rad_s, replan_rad = replan_deg, scale_tol = track_scale_tol,
// error_filter_s = track_error_filter_s (all controller.*), hold_s = period_s when
// controller.track_hold_comp (else 0); unsliced. The one construction for tether-fw's controller
// (which sets sliced) and tether-sim maneuver --law mintime.
MinTimeConfig mintime_config(const Params& p, double period_s);
inline constexpr double kMaxLatencyHolds = 10.0;
inline constexpr int kCommandHistory = 16;  // commands remembered for the prediction
inline constexpr double kReplanRetryS = 60.0;
inline constexpr double kScaleSteadyFrac = 0.02;
inline constexpr double kScaleMinShare = 0.01;
inline constexpr double kScaleMin = 0.25, kScaleMax = 4.0;  // estimates outside: ignored
inline constexpr double kScaleCond = 0.05;  // 1 - rho^2 at least: the two-parameter fit

class MinTimeTracker {
 public:
  // Plans (or, sliced, begins planning) from x at t_s towards target_rad; false when no plan
  // exists (known at once unsliced; sliced: only for a request that fails its validation).
  bool start(const Physics& model, double t_s, const TetherState& x, double target_rad,
             const MinTimeConfig& cfg);
  void reset() {
    have_plan_ = false;
    planning_ = false;
    detumble_ = false;
  }
  bool has_plan() const { return have_plan_; }
  // first plan not ready yet (not detumbling)
  bool planning() const { return planning_ && !have_plan_ && !detumble_; }
  bool replanning() const { return planning_ && have_plan_; }
  bool detumbling() const { return detumble_ && !have_plan_; }  // no plan exists: detumble_law
  // has_plan(), planning() or detumbling(): step() may be called.
  bool active() const { return have_plan_ || planning_ || detumble_; }
  const Plan& plan() const { return plan_; }
  // Requires active(). ref() is the plan point of the last step (at t_s). latency_s: see the
  // sampled-data compensation above (ignored when cfg.hold_s = 0).
  ControlOutput step(const Physics& model, double t_s, const TetherState& x,
                     double latency_s = 0.0);
  const PlanPoint& ref() const { return ref_; }
  // The last step's application time t_a and the state predicted there (t_s and x when
  // hold_s = 0).
  double applied_at_s() const { return t_apply_s_; }
  const TetherState& predicted() const { return x_apply_; }
  uint64_t plans() const { return plans_; }
  uint64_t replans() const { return replans_; }
  uint64_t failures() const { return failures_; }  // plans that did not exist
  uint64_t detumbles() const { return detumbles_; }  // detumble phases begun
  uint64_t slices() const { return slices_; }      // planner slices run inside step()
  double error_integral_rad_s() const { return e_int_rad_s_; }  // z (integral action)
  double ed_scale() const { return k_use_; }          // the ED scale the law uses (1: model)
  double ed_scale_estimate() const { return k_hat_; }  // the last estimate (1 before one)
  double ed_res_offset_ohm() const { return d_use_; }     // the Res_i offset d the law uses
  uint64_t corrections() const { return corrections_; }  // corrected models adopted

 private:
  void adopt(const Physics& model, double t_s);
  // What a plan job is for: a plan with no plan flown (the detumble's retries), a re-plan of the
  // plan flown, or a re-plan after a drift beyond detumble_drift_rad_ (which, when no plan
  // exists from there, drops the old plan and detumbles).
  enum class JobKind { Plan, Replan, ReplanFar };
  // Starts the plan job from `from` at t_a toward the plan's target on the job's model
  // (job_corr_ when set): adopted at once when the request fails its validation, stepped to
  // completion and adopted when unsliced, otherwise sliced over the following steps.
  void start_job(const Physics& model, double t_a, const TetherState& from, JobKind kind);
  const Physics& law_physics(const Physics& model) const { return corr_ ? *corr_ : model; }
  const Physics& job_physics(const Physics& model) const { return job_corr_ ? *job_corr_ : model; }
  void estimate_scale(const Physics& model, double t_s, const TetherState& x);
  // The state at t1_s from x at t0_s under the commands sent (hold_s > 0).
  TetherState predict(const Physics& ph, double t0_s, TetherState x, double t1_s) const;
  void remember(const Physics& model, double t_apply_s, const ResistorInput& u);
  struct Sent {
    double t_s;  // when it applies
    double g_S;
  };
  std::array<Sent, kCommandHistory> sent_{};
  int sent_n_ = 0;
  double t_apply_s_ = 0.0;
  TetherState x_apply_{};
  std::optional<Physics> corr_{};      // the corrected model in use (none: the model)
  std::optional<Physics> job_corr_{};  // the model the running PlanJob plans for
  double k_use_ = 1.0, k_job_ = 1.0, k_hat_ = 1.0;
  double s_uy_ = 0.0, s_uu_ = 0.0, est_s_ = 0.0;
  double s_uv_ = 0.0, s_vv_ = 0.0, s_vy_ = 0.0;  // v = u G (the two-parameter fit)
  double q_uu_ = 0.0, q_uy_ = 0.0;               // u / (1 + d_use G) (the fit with d held)
  double d_use_ = 0.0, d_job_ = 0.0, d_hat_ = 0.0;
  TetherState prev_x_{};
  double prev_g_S_ = 0.0, prev2_g_S_ = 0.0, prev_t_s_ = 0.0;
  int prev_n_ = 0;  // commands recorded since start() (0, 1, 2 = both prev_g and prev2_g)
  uint64_t corrections_ = 0;
  Plan plan_{};
  PlanJob job_{};
  bool have_plan_ = false;
  bool planning_ = false;
  bool detumble_ = false;
  uint64_t detumbles_ = 0;
  JobKind job_kind_ = JobKind::Plan;  // the running job's
  // controller.track_detumble_energy_rad2_s2, track_detumble_drift_deg (in rad) and
  // track_scale_window_s of the model's params, read at start()
  double detumble_energy_rad2_s2_ = ControllerParams{}.track_detumble_energy_rad2_s2;
  double detumble_drift_rad_ = deg_to_rad(ControllerParams{}.track_detumble_drift_deg);
  double scale_window_s_ = ControllerParams{}.track_scale_window_s;
  bool job_rebase_ = false;
  bool first_rebase_ = false;  // unsliced first plan from rest: starts at the first step's t_a
  double hold_res_u_ohm_ = 0.0;
  MinTimeConfig cfg_{};
  PlanPoint ref_{};
  double retry_after_s_ = 0.0;
  uint64_t plans_ = 0;
  uint64_t replans_ = 0;
  uint64_t failures_ = 0;
  uint64_t slices_ = 0;
  double e_int_rad_s_ = 0.0;
  double last_t_s_ = 0.0;
  bool have_last_t_ = false;
  double e_filt_rad_ = 0.0;  // the filtered angle error about the plan (error_filter_s > 0)
  bool have_e_filt_ = false;
  uint64_t e_filt_plan_ = 0;  // plans_ when e_filt_ was last set
};

// tether-sim maneuver --law mintime: simulate_maneuver (common/simulate.hpp) with the tracker
// instead of Eq. 13 (same fixed-step RK4 truth plant, zero-order hold, settle definition and
// result fields); plans are computed at once (cfg.sliced is ignored). plan_ok = false when no
// plan exists (nothing is simulated).
//
// timing: the rig's real-time loop offline. The controller samples every period_s (a whole
// number of dt_s; 0 = every step) and its command reaches the plant latency_s after the sample
// (applied from the first step boundary at or after that time, held until the next command
// applies), as over the bus with a fixed phase between the two processes' loops; the tracker is
// told latency_s. Before the first command applies the plant holds the start's equilibrium
// resistance when there is one in range (else the first command). The defaults are the
// lockstep rig: a command every step, applied at the sample's instant. Counted per step as
// before (saturated_s: the steps whose latest command saturated). period_s not a whole number
// of steps, or latency_s < 0 or not finite: std::invalid_argument.
struct LoopTiming {
  double period_s = 0.0;
  double latency_s = 0.0;
};
struct MinTimeManeuver {
  bool plan_ok = false;
  Plan plan{};
  ManeuverResult result{};
  uint64_t replans = 0;
  uint64_t corrections = 0;  // MinTimeTracker::corrections()
  double ed_scale = 1.0;     // MinTimeTracker::ed_scale() at the end
  double ed_res_offset_ohm = 0.0;  // MinTimeTracker::ed_res_offset_ohm() at the end
};
MinTimeManeuver simulate_mintime_maneuver(const Physics& truth, const Physics& model,
                                          double from_rad, double to_rad,
                                          const MinTimeConfig& cfg, double duration_s,
                                          double dt_s,
                                          const std::function<void(const Sample&)>& on_sample,
                                          double sample_every_s = 0.0,
                                          const LoopTiming& timing = {});

}  // namespace tether
