// Physics of a rigid electrodynamic tether hanging from a satellite on a prescribed orbit in the
// magnetic equatorial plane (AIAA Engineering Note "Equilibrium-to-Equilibrium Maneuvers of Rigid
// Electrodynamic Tethers"). Notation: theta1 = satellite's angular position, theta2 = tether
// angle in the orbital frame (e_r, e_theta), r = orbit radius, L = tether length,
// m_c = tether mass, B = mu0/4pi M_dp / r^3 (non-tilted centred dipole, constant along L).
//
// Equations implemented (paper numbering):
//   Eq. 2  emf  eps = B L [ -rdot sin(theta2) + r theta1dot cos(theta2) + L/2 (theta1dot + theta2dot) ]
//   Linear I-V: I = eps / Res,  Res = Res_u + Res_i (control resistor in series with the
//          tether's inherent resistance Res_i = resistivity L / A). Dissipated power P = I^2 Res.
//          Open circuit: I = 0, P = 0, Res = +inf.
//   Eq. 3  F = (B^2 L^2 / Res) [ ...same bracket... ]; the force vector is -F b2.
//   Eq. 5  generalized force F_theta2 = -F L / 2.
//   Eq. 9  (m_c L^2/3) theta2ddot = m_c L/2 sin(theta2) (rddot - r theta1dot^2)
//                                 - m_c L/2 cos(theta2) (r theta1ddot + 2 rdot theta1dot)
//                                 - (m_c L^2/3) theta1ddot
//                                 + GM m_c sin(theta2)/r [ (1/2)(L/r) - (L/r)^2 cos(theta2) ]
//                                 + F_theta2
//          with r(t), theta1(t) prescribed by orbit(t): a circular orbit (eccentricity 0) or a
//          Keplerian ellipse (eccentricity > 0, semi-major axis = orbit.radius_m, perigee at
//          t = 0 with theta1 = 0); B follows 1/r^3 along it.
//   Eq. 10 circular orbit (rdot = rddot = theta1ddot = 0, theta1dot = omega = sqrt(GM/r^3)):
//          (m_c L^2/3) theta2ddot = -m_c L^2 omega^2 sin cos - (B^2 L^3 / 2 Res)
//                                   [ r omega cos(theta2) + L/2 (omega + theta2dot) ]
//
// Model assumption: uniform tether (l_c = L/2, inertia about the pin m_c L^2/3), as in Eq. 9;
// params tether.lc_fraction is fixed at 0.5 for that reason.
//
// Truth-plant effects (the ladder; each off by default, and then the code path is the paper's
// bit for bit; model_physics() never has them: the controller's law is Eq. 13 on Eq. 9):
//
// Effect 2, corotating plasma (field.corotating_plasma = 1). The ionosphere rotates with the
//   Earth at omega_E (field.earth_rotation_rad_s, sidereal 7.2921150e-5 rad/s, IERS Conventions
//   (2010), IERS Technical Note 36, ch. 1). The emf is the integral of (v - omega_E z x R) x B
//   along the tether (the motional emf in the frame of the plasma, e.g. Sanmartin,
//   Martinez-Sanchez & Ahedo, J. Propulsion Power 9(3), 1993; Cosmo & Lorenzini, Tethers in
//   Space Handbook, 3rd ed., NASA MSFC, 1997). Assumed: a prograde orbit in the
//   equatorial plane of a non-tilted dipole; then z x e_r = e_theta, z x b = b_perp and
//   (omega_E z x R) . b_perp = omega_E (r cos theta2 + s): the bracket of Eq. 2 becomes
//       -rdot sin theta2 + r (theta1dot - omega_E) cos theta2 + L/2 (theta1dot - omega_E + theta2dot).
//   The Lorentz force I L x B does not depend on the plasma's motion; only the current does.
//   On a circle at rest the ED terms scale by (1 - omega_E/omega) = 0.9224 for the paper's orbit
//   (-7.8 %), so an equilibrium at Res holds without it at (Res_u + Res_i)/(1 - omega_E/omega).
//
// Effect 3, tilted and offset dipole turning with the Earth (field.tilted_dipole = 1; geometry,
//   IGRF-14 defaults, sources and what is neglected in common/field.hpp). The in-plane tether's
//   emf and in-plane torque see only the field's component B_n normal to the orbit plane, so
//   Eqs. 2-10 hold with B -> B_n(t) = TiltedDipole::normal_T(t, theta1(t), r(t)) (OrbitState::
//   field_T). Centred dipole: B_n = B cos(tilt), a constant; then ed_rest_scale and
//   ed_rate_scale carry the factor cos^2(tilt) and Eq. 11 is exact. With an offset B_n varies
//   around the orbit and over the day; Eq. 11 (equilibria, the plant's initial hold) then uses
//   the centred dipole's cos^2(tilt), which misses the orbit average of (r/|R - d|)^6 - 1
//   (second order in |d|/r: about +5 % for IGRF-14's 605 km offset). Tilt 0 and no offset: the
//   paper's physics bit for bit.
//
// Effect 5, ionosphere-limited current (field.oml = 1; model, sources, limits in common/oml.hpp):
//   the bare tether collects electrons at the OML rate on its anodic segment from an electron
//   density n_e(theta1) with a day/night terminator; the current I(s) grows from 0 at the anode
//   to I_L at the load (the paper's I = emf/(Res_u + Res_i) is its ceiling), and
//       F_theta2 = -B int_0^L s I(s) ds,  F = B int_0^L I(s) ds,  P = I_L^2 Res_u + int I^2 dRes_i
//   replace Eqs. 3-5 (electrical() reports I_L and P). The emf (Eq. 2, with effects 2 and 3) is
//   unchanged. The current is not linear in the emf, so ed_rest_scale/ed_rate_scale (Eq. 11)
//   do not describe this truth: its equilibria are not those of equilibria.hpp. Off: the
//   paper's physics bit for bit.
//
// Effect 7, tip mass (tether.tip_mass_kg = m_t > 0): a point mass at the free end. With
//   S1 = int s dm = m_c L/2 + m_t L (= m l_c, l_c = S1 / (m_c + m_t) != L/2) and
//   S2 = I = int s^2 dm = m_c L^2/3 + m_t L^2, Eq. 9 generalizes to (second-order gravity
//   expansion of -GM int dm/|R| about the pin, as in the paper)
//       I theta2ddot = S1 sin(theta2) (rddot - r theta1dot^2) - S1 cos(theta2) (r theta1ddot
//                      + 2 rdot theta1dot) - I theta1ddot + GM sin(theta2) [S1/r^2 - 3 I cos(theta2)/r^3]
//                      + F_theta2,
//   F_theta2 = -F L/2 (the conducting tether carries the current, the tip mass does not).
//   Checks: on a circle in open circuit the S1 terms cancel and theta2ddot = -3 omega^2 sin cos
//   for any mass distribution (libration at sqrt(3) omega; libration_energy() still conserved);
//   with current, the ED term is divided by I/I_0, I_0 = m_c L^2/3, so an equilibrium of the
//   uniform tether at total resistance Res holds with the tip mass at Res I_0 / I.
//
// Contracts:
//  - Physics is immutable after construction and cheap to copy; every method is a pure function
//    of its arguments (time is an argument; nothing reads a clock).
//  - derivatives() returns {theta2dot, theta2ddot} in rad/s and rad/s^2 (per-unit-inertia form
//    of Eq. 9: both sides divided by m_c L^2/3). On a circular orbit it equals
//    derivatives_circular() (Eq. 10) to rounding.
//  - A ResistorInput with open_circuit = true means no current; otherwise res_u_ohm must be
//    finite and Res_u + Res_i > 0 (the caller clamps; Physics does not).
//  - Angles are not wrapped by the dynamics (theta2 is continuous); wrap_angle_rad() maps any
//    angle to (-pi, pi].
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "common/field.hpp"
#include "common/oml.hpp"
#include "common/params.hpp"

namespace tether {

struct TetherState {
  double theta_rad = 0;   // theta2
  double rate_rad_s = 0;  // theta2-dot
};

struct ResistorInput {
  bool open_circuit = false;
  double res_u_ohm = 0;  // control resistance, ignored when open_circuit
};

// Prescribed satellite motion at time t.
struct OrbitState {
  double r_m, r_dot_m_s, r_ddot_m_s2;
  double theta1_rad, theta1_dot_rad_s, theta1_ddot_rad_s2;
  double field_T;  // B = mu0/4pi M / r^3 at r(t); with effect 3, B_n (common/field.hpp)
};

struct Electrical {
  double emf_V;          // Eq. 2
  double current_A;      // emf / Res (0 in open circuit)
  double power_W;        // I^2 Res (0 in open circuit)
  double res_total_ohm;  // Res_u + Res_i (+inf in open circuit)
};

class Physics {
 public:
  explicit Physics(const Params& p);

  const Params& params() const { return p_; }
  const Derived& derived() const { return d_; }
  bool circular() const { return circular_; }

  // Circular orbit (eccentricity == 0) or Kepler ellipse: Kepler's equation M = E - e sin E is
  // solved by Newton iteration to machine precision; r, rdot, rddot, theta1dot, theta1ddot are
  // the analytic two-body expressions (rddot = h^2/r^3 - GM/r^2, theta1ddot = -2 rdot theta1dot / r).
  OrbitState orbit(double t_s) const;

  // Eq. 2 emf, current, I^2 Res power and total resistance.
  Electrical electrical(double t_s, const TetherState& x, const ResistorInput& u) const;
  // Eq. 3: magnitude F of the electrodynamic force (the vector is -F b2), N. 0 in open circuit.
  double force_N(double t_s, const TetherState& x, const ResistorInput& u) const;
  // Eq. 5: F_theta2 = -F L / 2, N m.
  double generalized_force_N_m(double t_s, const TetherState& x, const ResistorInput& u) const;

  // Eq. 9 with the prescribed orbit: {theta2dot, theta2ddot}.
  TetherState derivatives(double t_s, const TetherState& x, const ResistorInput& u) const;
  // Same as derivatives() with the resistor given as the total conductance 1/(Res_u + Res_i) in
  // siemens (0 = open circuit): the form the fixed-step integrator uses (one division per step).
  TetherState derivatives_conductance(double t_s, const TetherState& x, double conductance_S) const;
  // derivatives_conductance() with sin and cos of x.theta_rad given by the caller (an
  // integrator that forms them more cheaply); the same expressions otherwise.
  TetherState derivatives_conductance_sc(double t_s, const TetherState& x, double sin_theta,
                                         double cos_theta, double conductance_S) const;
  // Eq. 9 and the emf of Eq. 2 at an orbit state the caller evaluated once (o = orbit(t_s)),
  // with one sin/cos of theta2 for both: bit for bit derivatives_conductance(t_s, x, g) and
  // electrical(t_s, x, open circuit).emf_V.
  struct DerivativesEmf {
    TetherState d;
    double emf_V;
  };
  DerivativesEmf derivatives_and_emf(const OrbitState& o, const TetherState& x,
                                     double conductance_S) const;
  // Eq. 10 written out independently (circular orbit of radius orbit.radius_m, omega from
  // derived()); valid for any params but only the circular case is physical.
  TetherState derivatives_circular(const TetherState& x, const ResistorInput& u) const;

  // 1/2 thetadot^2 + 3/2 omega^2 sin^2 theta (energy per unit inertia m_c L^2/3, J/(kg m^2)),
  // conserved by Eq. 10 in open circuit; with current, d/dt = theta2dot F_theta2 / (m_c L^2/3).
  double libration_energy(const TetherState& x) const;
  // How the truth effects scale the ED terms of Eq. 10 on the circle (1.0 exactly when off):
  // theta2ddot = -3 w^2 sin cos - (3 B^2 L / (2 m_c Res)) [ ed_rest_scale() w (r cos + L/2)
  //              + ed_rate_scale() L/2 theta2dot ],
  // ed_rate_scale = c_t^2 I_0 / I (tip mass), ed_rest_scale = c_t^2 (1 - w_p / w) I_0 / I (w_p =
  // omega_E with the corotating plasma; c_t = cos(tilt) with the tilted dipole, else 1).
  // Eq. 11 and its linearization (common/equilibria.hpp) use them.
  double ed_rest_scale() const { return ed_rest_scale_; }
  double ed_rate_scale() const { return ed_rate_scale_; }
  // m_c L^2 / 3 (+ m_t L^2 with a tip mass), kg m^2.
  double inertia_kg_m2() const { return inertia_; }

 private:
  Params p_;
  Derived d_;
  bool circular_;
  double inertia_;      // m_c L^2/3
  double mean_motion_;  // sqrt(GM/a^3)
  double h_;            // specific angular momentum sqrt(GM a (1-e^2))
  double p_semi_;       // semi-latus rectum a (1-e^2)
  double field_k_;      // mu0/4pi M
  double k_arm_;        // m_c (L/2) / I
  double k_grav_;       // GM m_c / I
  double k_force_;      // L^3 / (2 I)
  double plasma_rad_s_; // omega_E with the corotating plasma (effect 2), else 0
  double g1_;           // S1 / (m_c L): 0.5 for the uniform tether (effect 7)
  double g2_;           // 3 S2 / (m_c L^2): 1 for the uniform tether (effect 7)
  double ed_rest_scale_ = 1.0;
  double ed_rate_scale_ = 1.0;
  TiltedDipole dip_;    // effect 3's field (used when tilt_)
  bool tilt_ = false;   // field.tilted_dipole: OrbitState::field_T is B_n (common/field.hpp)
  bool oml_ = false;    // field.oml: the OML current profile (effect 5, common/oml.hpp)
  double oml_k_per_ne_; // k_oml / n_e for the round wire's perimeter
  double sun_rad_;      // the Sun's inertial longitude
  bool fast_circle_;    // circular, B constant and no OML: derivatives skip orbit(t)
  OrbitState circ_;     // the circular orbit (theta1 left at 0: Eq. 9 does not use it)
  double circ_inv_r_;   // 1 / r of the circular orbit
  TetherState eq9(const OrbitState& o, double inv_r, double s, double c, double rate,
                  double inv_res) const;
  OmlProfile oml(const OrbitState& o, double emf_V, double res_u_ohm) const;
  friend TetherState rk4_step(const Physics&, double, const TetherState&, const ResistorInput&,
                              double);
};

namespace physics_detail {
// Bracket of Eq. 2/3: -rdot sin + r (theta1dot - w_p) cos + L/2 (theta1dot - w_p + theta2dot),
// w_p = omega_E with the corotating plasma, else 0 (the paper's bracket, bit for bit).
inline double emf_bracket(const OrbitState& o, double s, double c, double L, double rate,
                          double w_p) {
  const double w_rel = o.theta1_dot_rad_s - w_p;
  return -o.r_dot_m_s * s + o.r_m * w_rel * c + 0.5 * L * (w_rel + rate);
}
}  // namespace physics_detail

// Inline so that integrators in other files (simulate_natural's adaptive runs) avoid a call per
// stage; the same expressions as before, so the same results.
[[gnu::always_inline]] inline TetherState Physics::eq9(const OrbitState& o, double inv_r,
                                                     double s, double c, double rate,
                                                     double inv_res) const {
  using physics_detail::emf_bracket;
  const double L = p_.tether.length_m;
  const double lr = L * inv_r;
  // Eq. 9 divided by the inertia m_c L^2/3: k_arm = m_c (L/2) / I, k_grav = GM m_c / I.
  double acc = k_arm_ * (s * (o.r_ddot_m_s2 - o.r_m * o.theta1_dot_rad_s * o.theta1_dot_rad_s) -
                         c * (o.r_m * o.theta1_ddot_rad_s2 + 2.0 * o.r_dot_m_s * o.theta1_dot_rad_s)) -
               o.theta1_ddot_rad_s2 + k_grav_ * s * inv_r * (g1_ * lr - g2_ * lr * lr * c);
  if (oml_) {  // effect 5: F_theta2 = -B int s I(s) ds (common/oml.hpp)
    if (inv_res > 0.0) {
      const double emf = o.field_T * L * emf_bracket(o, s, c, L, rate, plasma_rad_s_);
      acc -= o.field_T * oml(o, emf, 1.0 / inv_res - d_.res_i_ohm).moment_A_m2 / inertia_;
    }
    return TetherState{rate, acc};
  }
  // F_theta2 / I = -(B^2 L^3 / (2 Res I)) [bracket]  (Eqs. 3, 5)
  acc -= o.field_T * o.field_T * k_force_ * inv_res * emf_bracket(o, s, c, L, rate, plasma_rad_s_);
  return TetherState{rate, acc};
}

inline TetherState Physics::derivatives_conductance(double t_s, const TetherState& x,
                                                    double conductance_S) const {
  const double s = std::sin(x.theta_rad);
  const double c = std::cos(x.theta_rad);
  if (fast_circle_) {  // orbit(t) without theta1, which Eq. 9 does not use
    return eq9(circ_, circ_inv_r_, s, c, x.rate_rad_s, conductance_S);
  }
  const OrbitState o = orbit(t_s);
  return eq9(o, 1.0 / o.r_m, s, c, x.rate_rad_s, conductance_S);
}

[[gnu::always_inline]] inline TetherState Physics::derivatives_conductance_sc(double t_s, const TetherState& x,
                                                       double sin_theta, double cos_theta,
                                                       double conductance_S) const {
  if (fast_circle_) return eq9(circ_, circ_inv_r_, sin_theta, cos_theta, x.rate_rad_s, conductance_S);
  const OrbitState o = orbit(t_s);
  return eq9(o, 1.0 / o.r_m, sin_theta, cos_theta, x.rate_rad_s, conductance_S);
}

// The controller's Physics: built from the model (model_params(p), common/params.hpp), the
// physics its control law and target checks use.
Physics model_physics(const Params& p);
// The plant's Physics: built from the truth (p's orbit, tether, field), the physics the plant
// integrates. Identical to model_physics(p) when model_mismatch(p) is empty.
Physics truth_physics(const Params& p);

// The truth-plant effects switched on in p's truth (orbit, tether, field), in ladder order:
// "elliptic_orbit" (orbit.eccentricity > 0), "corotating_plasma", "tilted_dipole" (and
// "dipole_offset" when it has an offset), "oml_current", "tip_mass", "tether_temperature"
// (tether.thermal), "bank_heat" (actuator.bank_thermal; both in common/thermal.hpp). Empty: the paper's
// Eq. 10 physics. The "physics" key of the programs' startup JSON and logs.
std::vector<std::string> truth_effects(const Params& p);

// One fixed RK4 step, input held constant over the step: Boost.Odeint's runge_kutta4 written
// out with the same operations in the same order (zero coefficients included), so bit for bit
// runge_kutta4<std::array<double, 2>>::do_step on this right-hand side (tested), with the
// stage right-hand side inlined (about 0.6x the time of the generic stepper).
// Implementation note: the four stage angles differ by h*rate; sin/cos of a stage angle within
// 0.01 rad of the first stage's are formed by the addition theorem with Taylor series of the
// small difference (truncation < 3e-18), saving three sincos calls per step; results equal
// plain evaluation to rounding (tested).
TetherState rk4_step(const Physics& ph, double t_s, const TetherState& x, const ResistorInput& u,
                     double dt_s);

// sin and cos of theta from those of a reference angle (rk4_step's stages): within 0.01 rad of
// th_ref by the addition theorem with Taylor series of d = theta - th_ref (truncation below
// 3e-18 for sin, 3e-21 for cos; multiplications by constant reciprocals, not divisions);
// farther, theta becomes the reference (s_ref, c_ref by std::sin/std::cos).
inline void sincos_from_reference(double theta, double& th_ref, double& s_ref, double& c_ref,
                                  double& s, double& c) {
  const double d = theta - th_ref;
  if (std::abs(d) < 1e-2) {
    constexpr double k6 = 1.0 / 6.0, k20 = 1.0 / 20.0, k12 = 1.0 / 12.0, k30 = 1.0 / 30.0;
    const double d2 = d * d;
    const double sd = d - d * d2 * k6 * (1.0 - d2 * k20);
    const double cd = 1.0 - 0.5 * d2 * (1.0 - d2 * k12 * (1.0 - d2 * k30));
    s = s_ref * cd + c_ref * sd;
    c = c_ref * cd - s_ref * sd;
  } else {
    th_ref = theta;
    s = s_ref = std::sin(th_ref);
    c = c_ref = std::cos(th_ref);
  }
}

// Angle to (-pi, pi]: remainder(a, 2 pi), -pi mapped to pi (wrap_angle_remainder_rad). The
// near range is inline and bit for bit the same: a itself on (-pi, pi], a -/+ 2 pi on (pi, 9)
// and (-9, -pi] (the nearest multiple of 2 pi is 1 there, and the difference is exact by
// Sterbenz's lemma); beyond, and for NaN, remainder().
double wrap_angle_remainder_rad(double a);
inline double wrap_angle_rad(double a) {
  constexpr double kPi = 3.14159265358979323846;
  constexpr double kTwoPi = 2.0 * kPi;
  if (a > -kPi && a <= kPi) return a;
  if (a > kPi && a < 9.0) return a - kTwoPi;
  if (a <= -kPi && a > -9.0) return -(-a - kTwoPi);  // -0.0 at -2 pi, as remainder() gives
  return wrap_angle_remainder_rad(a);
}

constexpr double deg_to_rad(double d) { return d * 3.14159265358979323846 / 180.0; }
constexpr double rad_to_deg(double r) { return r * 180.0 / 3.14159265358979323846; }

}  // namespace tether
