// Feedback-linearizing set-point control through the series resistor (paper Sec. IV).
//
// Eq. 13:  Res_u = (term1 + term2) / (term3 + term4) - Res_i
//   term1 = (3 B^2 L / 2 m_c) r theta1dot [cos(theta2) + L/(2r)]
//   term2 = (3 B^2 L^2 / 4 m_c) theta2dot
//   term3 = K1 theta2dot + K2 e,   e = wrap(theta2 - theta2f) in (-pi, pi]
//   term4 = -3 theta1dot^2 sin(theta2) cos(theta2)
// which, inserted into Eq. 9/10, gives the closed loop  e'' + K1 e' + K2 e = 0  (Eqs. 14-15),
// K1 = 2 zeta wn, K2 = wn^2. On a circular orbit (Physics::circular()) this is the law, computed
// exactly as written above.
//
// Elliptic orbit (eccentricity > 0): the exact feedback-linearizing law for Eq. 9. Eq. 9 per unit
// inertia is  theta2ddot = f(theta2, t) - (3 B^2 L / (2 m_c Res)) [bracket of Eq. 2],  with
//   f = (3/2L) [ sin(theta2) (rddot - r theta1dot^2 + GM/r^2)
//                - cos(theta2) (r theta1ddot + 2 rdot theta1dot) ]
//       - theta1ddot - 3 (GM/r^3) sin(theta2) cos(theta2)
// (the GM/r^2 term is Eq. 9's (1/2)(L/r) gravity term; on a circle GM/r^2 = r theta1dot^2 and f
// reduces to term4). Asking theta2ddot = -K1 theta2dot - K2 e gives the same form
// Res = (term1 + term2) / (term3 + term4) with
//   term1 = (3 B^2 L / 2 m_c) [ r theta1dot (cos(theta2) + L/(2r)) - rdot sin(theta2) ]
//   term4 = f
// and term2, term3 as above; r, rdot, rddot, theta1dot, theta1ddot and B = B(r) from
// Physics::orbit(t). The closed loop is then e'' + K1 e' + K2 e = 0 on the ellipse as well (up to
// the sample-and-hold of the caller).
//
// Actuator mapping (a passive resistor in [0, actuator.res_u_max_ohm], or open):
//   unclamped finite and in [0, max]    -> command it,          Saturation::None
//   unclamped in [-Res_i, 0)            -> command 0,           Saturation::Low
//     (the law asks for more conductance than a short circuit gives: 0 is the nearest)
//   unclamped < -Res_i, i.e. Res_u + Res_i < 0: the law asks for a NEGATIVE conductance (a torque
//     of the sign no current can make); the nearest a passive resistor gets is no current:
//                                        open circuit,          Saturation::OpenCircuit
//     (commanding 0 here, as a plain clamp to [0, max] would, gives the largest current and so the
//     largest torque of the WRONG sign: a tether resumed while swinging was driven over -90 deg)
//   unclamped finite and > max          -> command max,         Saturation::High
//   unclamped not finite (denominator 0 -> +-inf, or 0/0 -> NaN): the law asks for Res = inf,
//                                        i.e. zero current -> open circuit, Saturation::OpenCircuit
//   (res_u_ohm of an open-circuit command is set to max for display.)
// res_u_unclamped_ohm always carries Eq. 13 as computed.
//
// Gain selection (Eqs. 16-17), critically damped (zeta = 1): along the analytic trajectory
//   e(t) = e0 (1 + wn t) exp(-wn t),  e0 = theta20 - theta2f,
//   term2(t) = (3 B^2 L^2 / 4 m_c) (-wn^2 e0 t exp(-wn t)),  peak (3B^2L^2/4m_c) wn |e0| / e
//   term3(t) = wn^2 e0 exp(-wn t) (1 - wn t),                 peak wn^2 |e0|   (at t = 0)
// gains_wn_max = the largest wn with  peak|term2| <= |term1|/10  and  peak|term3| <= |term4|/10,
// term1 and term4 taken at the two end equilibria (the smaller magnitude of the two: the
// conservative choice; they are the steady terms the transients are compared with). The peaks
// are found by sampling the analytic trajectory in tau = wn t (not from the closed forms above,
// which the tests use as an independent check); peak2 ~ wn and peak3 ~ wn^2, so each bound is
// then solved for wn directly. Note: when the path crosses theta2 = -90 deg
// term1 and term4 pass through zero and no wn guarantees positivity there; GainsReport says so.
#pragma once

#include <cstdint>

#include "common/physics.hpp"

namespace tether {

struct ControlGains {
  double k1_per_s;
  double k2_per_s2;
  static ControlGains from(double zeta, double wn_rad_s) {
    return ControlGains{2.0 * zeta * wn_rad_s, wn_rad_s * wn_rad_s};
  }
};

enum class Saturation : uint8_t { None, Low, High, OpenCircuit };
// The printed names, the same as the wire's (firmware/controller.hpp checks them against
// can::to_string(SaturationCode)): "none", "low", "high", "open_circuit".
constexpr const char* to_string(Saturation s) {
  switch (s) {
    case Saturation::None: return "none";
    case Saturation::Low: return "low";
    case Saturation::High: return "high";
    case Saturation::OpenCircuit: return "open_circuit";
  }
  return "?";
}

struct ControlOutput {
  ResistorInput command;       // after clamping to [0, actuator.res_u_max_ohm] (or open)
  double res_u_unclamped_ohm;  // Eq. 13 as computed (may be negative, huge, inf or NaN)
  Saturation saturation;
  double term1, term2, term3, term4;  // Eq. 13 numerator/denominator terms
};

// The actuator mapping of a law that asks for the circuit's total resistance total_ohm =
// Res_u + Res_i: res_u_unclamped_ohm = total_ohm - res_i_ohm, and the command clamped to
// [0, max_ohm]: open circuit when the total is negative or Res_u not finite, Low below 0, High
// above max_ohm. Sets command, res_u_unclamped_ohm and saturation of out.
void map_total_resistance(double total_ohm, double res_i_ohm, double max_ohm, ControlOutput& out);

// Eq. 13 as a pure function of time (orbit state), the sensed state and the target.
ControlOutput control_law(const Physics& ph, double t_s, const TetherState& sensed,
                          double target_rad, const ControlGains& g);

// Eqs. 16-17 criterion (critically damped); see above. Returns 0 if from == to.
double gains_wn_max(const Physics& ph, double from_rad, double to_rad);

struct GainsReport {
  double wn_max_rad_s;        // gains_wn_max
  double wn_max_term2_rad_s;  // bound from term2 <= term1/10 alone
  double wn_max_term3_rad_s;  // bound from term3 <= term4/10 alone
  double term1_ref;           // min |term1| over the two end equilibria
  double term4_ref;           // min |term4| over the two end equilibria
  double min_abs_term1_path;  // min |term1| along the analytic trajectory (0 if it crosses -90)
  double min_abs_term4_path;  // min |term4| along the analytic trajectory
  bool path_crosses_singular;  // trajectory passes through cos(th) = -L/2r (term1 = 0)
};
GainsReport gains_report(const Physics& ph, double from_rad, double to_rad);

}  // namespace tether
