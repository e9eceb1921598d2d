// Offline runs used by tether-sim and the tests.
//
// simulate_natural (Fig. 4): the tether starts at rest at from_rad and the control resistance is
//   stepped to res_u_ohm (held constant). Integrated with a Boost.Odeint dense-output stepper
//   (NaturalMethod: Bulirsch-Stoer by default, or Dormand-Prince 5(4)) at relative tolerance
//   rtol, on the scaled state y = (theta, rate/omega) with absolute tolerance = rtol (both
//   components O(1)). On an ellipse the swings are chaotic and a loose low-order solution
//   diverges from the true one within a day; the convergence in rtol is tested.
//   The error |theta - theta_eq| is checked on the dense output every check_every_s = 60 s (and
//   at every step end); the last crossing of each threshold is refined by bisection on the
//   dense output to ~1e-3 s. target_theta_rad = the stable equilibrium of Eq. 11 at res_u_ohm
//   nearest (wrapped) to the final angle; last_above_* are relative to it and equal duration_s
//   if the error is still above the threshold at the end, 0 if it never was.
//   on_sample (may be empty) receives a row every sample_every_s (> 0), starting at t = 0;
//   its ControlOutput holds the constant command (terms 0, saturation None).
//
// simulate_maneuver (Figs. 5-7): fixed-step RK4 at dt_s of the truth plant (with its thermal
//   states when effect 4 or 6 is on, exactly as Plant::step does: truth_step (common/thermal.hpp);
//   rk4_step bit for bit while both are off), the control law Eq. 13
//   (computed with the controller's model Physics) sampled from the true state at the start of
//   every step and held (zero-order hold) over it -- exactly what the
//   rig does in lockstep. settle_time_s = the last step time at which |wrap(theta - to)| > 0.1 deg
//   (0 if never; the end of the run counts as a step): SettleTracker (common/settle.hpp). min/max_res_u_ohm as commanded (after clamping; open circuit counts as max),
//   min/max_res_u_unclamped_ohm over finite unclamped values, saturated_s = total time with
//   Saturation != None. on_sample gets every step (sample_every_s = 0) or one row per
//   sample_every_s, plus the last row.
//   Note: the hold acts like a dt/2 delay on a slow loop; the settle time grows about linearly
//   with dt (Fig. 6 case: 14.42 h at dt = 0.1 s, 14.54 h at 1 s, 15.64 h at 10 s).
//
// Preconditions (programmer errors -> std::invalid_argument): duration_s > 0, dt_s > 0,
//   rtol in [1e-14, 1e-2], sample_every_s >= 0 (> 0 for simulate_natural), finite angles.
#pragma once

#include <functional>

#include "common/control.hpp"
#include "common/physics.hpp"
#include "common/thermal.hpp"

namespace tether {

struct Sample {
  double t_s;
  TetherState x;
  ControlOutput u;
  Electrical e;
  ThermalState th{};  // the truth's thermal state (effects 4, 6; initial values while off)
};

struct NaturalResult {
  double target_theta_rad;
  double last_above_5deg_s, last_above_1deg_s, last_above_0p1deg_s;
  double max_theta_rad;
  double min_theta_rad = 0;
  double final_theta_rad = 0;
  long steps = 0;  // accepted adaptive steps
};

// Adaptive integration of Eq. 9 with a constant input from t0_s to t1_s (Boost.Odeint controlled
// dense-output stepper: Dormand-Prince 5(4) or, for tight tolerances, Runge-Kutta-Fehlberg 7(8)
// via its controlled stepper), scaled state (theta, rate/omega), rtol = atol. observer (may be
// empty) gets the state at t0, every observe_every_s (> 0) and at t1. Returns the state at t1 and
// the number of accepted steps.
enum class AdaptiveMethod : unsigned char { Dopri5, Fehlberg78 };
struct AdaptiveRun {
  TetherState x;
  long steps;
};
AdaptiveRun integrate_adaptive(const Physics& ph, const TetherState& x0, const ResistorInput& u,
                               double t0_s, double t1_s, double rtol, AdaptiveMethod method,
                               const std::function<void(double, const TetherState&)>& observer,
                               double observe_every_s);

// The dense-output integrator of simulate_natural: Bulirsch-Stoer (Boost.Odeint
// bulirsch_stoer_dense_out, extrapolation of variable order; the default, for long and chaotic
// runs), Dormand-Prince 5(4) (runge_kutta_dopri5, the method SciPy's RK45 uses), or
// Runge-Kutta-Fehlberg 7(8) (runge_kutta_fehlberg78 in odeint's controlled_runge_kutta, the
// fastest at rtol <= 1e-8). Fehlberg 7(8) has no continuous extension of its own: between step
// ends (t0, t1 = t0 + h) theta is the quintic Hermite polynomial through theta, theta' and
// theta'' at both ends (exact values from the right-hand side: theta' = rate, theta'' = Eq. 9's
// acceleration) and the rate is that polynomial's derivative; its error is about
// h^6 |theta^(6)| / 46080 (theta), one order lower for the rate: for Fig. 4 at rtol 1e-10
// (h ~ 200 s) measured 5.8e-8 rad for theta and 1e-6 of omega for the rate against a step ending
// at the same instant (tested). The last step ends exactly at duration_s, so final_theta_rad is a
// step end. Its right-hand side forms sin/cos of a stage angle within 0.25 rad of the last
// exactly evaluated one by the addition theorem and the Taylor series of the difference (to
// d^13 / d^14 in Estrin's form, truncation below 1e-21; rounding a few 1e-16), libm's sincos
// beyond. Its checks: a step is not visited at all when the Bernstein hull of its quintic
// (bounds of theta over the step, widened by 1e-9 rad for rounding) shows that no check point
// in it can change a threshold's state or the running max/min; the result is bit for bit that
// of visiting every check point (tested), and about two thirds of the Fig. 4 steps are skipped.
enum class NaturalMethod : unsigned char { BulirschStoer, Dopri5, Fehlberg78 };
const char* to_string(NaturalMethod m);  // "bulirsch_stoer", "dopri5", "rkf78"

NaturalResult simulate_natural(const Physics& ph, double from_rad, double res_u_ohm,
                               double duration_s, double rtol,
                               const std::function<void(const Sample&)>& on_sample,
                               double sample_every_s,
                               NaturalMethod method = NaturalMethod::BulirschStoer);

namespace simulate_detail {
// The Fehlberg 7(8) run of simulate_natural (no samples) visiting every check point: the
// reference for the test that simulate_natural's shortcut (steps whose theta bounds show that
// no check in them changes a figure are not visited) gives the same result bit for bit.
NaturalResult simulate_natural_rkf78_every_check(const Physics& ph, double from_rad,
                                                 double res_u_ohm, double duration_s, double rtol);
}  // namespace simulate_detail

struct ManeuverResult {
  double settle_time_s, final_theta_rad, min_res_u_ohm, max_res_u_ohm, min_res_u_unclamped_ohm,
      saturated_s;
  double max_res_u_unclamped_ohm = 0;
  bool settled = false;        // |final error| <= 0.1 deg
  bool res_u_in_range = true;  // unclamped Res_u stayed within [0, res_u_max] at every step
  long steps = 0;
  // Effects 4 and 6 (common/thermal.hpp), over the step starts and the end: the truth's tether
  // temperature and Res_i(T) range (Res_i fixed while effect 4 is off), the bank's temperature
  // and power I^2 Res_u peaks, and the time its derating changed the commanded input (bank
  // power 0 while both effects are off: it is not computed then).
  double min_tether_K = 0, max_tether_K = 0, min_res_i_ohm = 0, max_res_i_ohm = 0;
  double max_bank_K = 0, max_bank_power_W = 0, derated_s = 0;
};

// One step's command into res: the commanded resistance cmd_ohm (what the plant is asked for)
// into [min_res_u_ohm, max_res_u_ohm], the law's unclamped value (when finite) into its range,
// and a saturated command's step h_s into saturated_s (res_u_in_range then false).
void count_command(ManeuverResult& res, double cmd_ohm, const ControlOutput& u, double h_s);

// The plant and the controller share one Physics (the model is the truth).
ManeuverResult simulate_maneuver(const Physics& ph, double from_rad, double to_rad,
                                 const ControlGains& g, double duration_s, double dt_s,
                                 const std::function<void(const Sample&)>& on_sample,
                                 double sample_every_s = 0.0);

// Truth and model apart: `truth` is integrated (and gives each Sample's electrical values); the
// control law is evaluated with `model` (the controller's Physics, model_physics()), which also
// supplies the actuator range it clamps to. With truth and model built from equal parameters the
// result is bit-identical to the one-Physics form.
ManeuverResult simulate_maneuver(const Physics& truth, const Physics& model, double from_rad,
                                 double to_rad, const ControlGains& g, double duration_s,
                                 double dt_s, const std::function<void(const Sample&)>& on_sample,
                                 double sample_every_s = 0.0);

}  // namespace tether
