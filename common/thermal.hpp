// Truth-plant effects 4 (tether temperature) and 6 (resistor-bank heat): lumped thermal states
// the plant integrates next to Eq. 9. Both are off by default; then nothing here runs and the
// plant's path is the paper's bit for bit (Res_i fixed, Res_u as commanded).
//
// Effect 4, tether temperature (tether.thermal = 1). One lumped temperature T (K) of the whole
// conductor, d = 2 sqrt(A / pi) its diameter, m_c = density A L its mass:
//   m_c c_p dT/dt = alpha_s S d L sun + alpha_s a S d L F max(0, cos z) sun_side
//                   + eps q_IR d L F + I^2 Res_i(T) - eps sigma pi d L T^4
//   Res_i(T) = rho0 max(0.05, 1 + alpha_T (T - T0)) L / A
// (the floor only guards the linear law far below its validity, T < ~40 K for aluminium, where
// the residual resistivity dominates; it is never reached in orbit)
// with
//   S = orbit.solar_constant_W_m2, 1361 W/m^2 (Kopp & Lean, Geophys. Res. Lett. 38, L01706, 2011);
//   a = orbit.albedo, 0.3, q_IR = orbit.earth_ir_W_m2, 237 W/m^2 (orbit averages, Gilmore (ed.),
//       Spacecraft Thermal Control Handbook vol. I, 2nd ed., Aerospace Press 2002, ch. 2);
//   F = (R_E / r)^2 the Earth's view factor of a nadir-facing element (Gilmore ch. 2), R_E =
//       orbit.earth_radius_m, 6378137 m (WGS 84 equatorial radius);
//   alpha_s = tether.absorptivity 0.15, eps = tether.emissivity 0.05: bare (unpolished) aluminium,
//       in the ranges alpha_s 0.09-0.2, eps 0.03-0.1 of Gilmore, App. A (optical properties);
//   c_p = tether.specific_heat_J_kg_K, 897 J/(kg K) for aluminium at 298 K (CRC Handbook of
//       Chemistry and Physics);
//   rho0 = tether.resistivity_ohm_m (the paper's 27.4 nOhm m) at T0 = tether.resistivity_ref_K,
//       293.15 K; alpha_T = tether.resistivity_temp_coeff_per_K, 0.0039 /K for aluminium at
//       20 C (CRC Handbook; Matula, J. Phys. Chem. Ref. Data 8, 1147 (1979) gives drho/dT ~
//       1.1e-10 Ohm m/K at 293 K, alpha_T ~ 0.0042 /K);
//   sigma = 5.670374419e-8 W/(m^2 K^4) (CODATA 2018).
// Geometry assumed: the sun term takes the projected area d L (sun normal to the tether: the
// upper bound; the tether swings in the orbit plane, the sun is near it). Infrared emission
// from the whole surface pi d L. Albedo only on the day side, scaled by the cosine of the
// satellite's solar zenith angle z (cos z = r_hat . s_hat), a standard simplification (Gilmore
// ch. 2). The sun direction s_hat is fixed in inertial space over a run: at orbit.sun_longitude_deg
// from theta1 = 0 in the orbit plane and orbit.sun_declination_deg out of it. Eclipse: cylindrical
// shadow, the satellite is in shadow when r . s_hat < 0 and |r - (r . s_hat) s_hat| < R_E
// (sun = 0, else 1; no penumbra).
// The tether's current I = emf / (Res_u + Res_i(T)) and its force use Res_i(T): Eq. 13 in the
// controller still subtracts the model's fixed Res_i.
// Checks (tests/common/thermal_test.cpp): the steady state under a frozen environment against
// the closed-form radiative balance, the small-signal time constant against
// m_c c_p / (4 eps sigma pi d L T^3), the eclipse fraction against asin(R_E / r) / pi.
//
// Effect 6, resistor-bank heat (actuator.bank_thermal = 1). The control resistor dissipates
// P = I^2 Res_u (about 620 W at Res_u = 545.8 Ohm in the paper's hold at -14.08 deg). One lumped
// bank temperature T_b with heat capacity C_b = actuator.bank_heat_capacity_J_K and a linear
// conductance G_b = actuator.bank_conductance_W_K to a sink at actuator.bank_sink_K:
//   C_b dT_b/dt = P - G_b (T_b - T_sink)
// integrated exactly over each plant substep with P held (zero-order hold, as the resistor is):
//   T_b(t + h) = T_inf + (T_b - T_inf) exp(-G_b h / C_b),  T_inf = T_sink + P / G_b.
// Derating (the model chosen): the linear power-derating curve of power resistors (rated power
// P_r = actuator.bank_rated_power_W up to T_knee = actuator.bank_derate_start_K, falling linearly
// to 0 at T_max = actuator.bank_max_K; the curve of IEC 60115-1 and power-resistor datasheets):
//   P_allowed(T_b) = P_r                                  for T_b <= T_knee
//                  = P_r (T_max - T_b) / (T_max - T_knee)  between, 0 above T_max.
// The bank's own protection holds P <= P_allowed by raising the applied resistance: as the
// dissipation emf^2 R / (R + Res_i)^2 falls with R for R > Res_i, the smallest admissible R is
// the larger root of P_a R^2 + (2 P_a Res_i - emf^2) R + P_a Res_i^2 = 0 (open circuit when
// P_a = 0). The floor is computed at the start of each substep from the emf there and held over
// it; while it acts the plant reports `derated`. A derated bank cannot hold low resistance, so
// the controller's Eq. 13 loses authority exactly where it asks for the most current.
//
// Contracts: pure functions of their arguments; no clock, no I/O. Thermal is cheap to copy.
#pragma once

#include "common/params.hpp"
#include "common/physics.hpp"

namespace tether {

struct ThermalState {
  double tether_K = 293.15;  // lumped tether temperature (effect 4)
  double bank_K = 293.15;    // lumped resistor-bank temperature (effect 6)
};

// What the truth plant integrates: Eq. 9's state and the thermal states.
struct TruthState {
  TetherState x{};
  ThermalState th{};
};

// Solar environment of the satellite at one point of the orbit.
struct SunView {
  double sunlit;       // 1 in sunlight, 0 in the cylindrical shadow
  double cos_zenith;   // r_hat . s_hat (albedo only where > 0 and sunlit)
  double view_factor;  // (R_E / r)^2
};

inline constexpr double kStefanBoltzmann_W_m2_K4 = 5.670374419e-8;  // CODATA 2018

class Thermal {
 public:
  explicit Thermal(const Params& p);

  bool tether_on() const { return tether_on_; }
  bool bank_on() const { return bank_on_; }
  bool any_on() const { return tether_on_ || bank_on_; }

  // The initial thermal state (tether.initial_temp_K, actuator.bank_initial_K).
  ThermalState initial() const;

  // Res_i(T); the fixed Derived::res_i_ohm when effect 4 is off (T ignored).
  double res_i_ohm(double tether_K) const;

  SunView sun_view(const OrbitState& o) const;
  // Absorbed environmental power (sun, albedo, Earth infrared), W.
  double environment_W(const SunView& v) const;
  // Radiated power eps sigma pi d L T^4, W.
  double radiated_W(double tether_K) const;
  // dT/dt of the tether, K/s, given the environment and the Joule power I^2 Res_i(T).
  double tether_dT_dt(const SunView& v, double tether_K, double joule_W) const;
  double tether_heat_capacity_J_K() const { return heat_capacity_; }
  double tether_diameter_m() const { return diameter_; }

  // Effect 6: the power the bank may dissipate at bank_K (P_allowed above).
  double bank_allowed_W(double bank_K) const;
  // The resistance the protected bank applies for a request res_u_ohm: res_u_ohm itself when
  // its dissipation emf^2 R / (R + res_i)^2 <= allowed_W, else the larger root above (+inf =
  // open circuit when allowed_W <= 0 or the root exceeds res_u_max_ohm).
  static double bank_limit_ohm(double emf_V, double res_i_ohm, double allowed_W,
                               double res_u_ohm, double res_u_max_ohm);
  // T_b after h seconds at constant power P (exact solution of the bank's linear ODE).
  double bank_after(double bank_K, double power_W, double h_s) const;

 private:
  bool tether_on_;
  bool bank_on_;
  double res_i0_ohm_;      // rho0 L / A
  double alpha_T_;
  double T0_;
  double diameter_;
  double heat_capacity_;   // m_c c_p
  double k_sun_;           // alpha_s S d L
  double k_albedo_;        // alpha_s a S d L
  double k_ir_;            // eps q_IR d L
  double k_rad_;           // eps sigma pi d L
  double earth_radius_;
  double sun_x_, sun_y_, sun_z_;  // s_hat in the orbit frame (x toward theta1 = 0)
  double init_tether_K_, init_bank_K_;
  double bank_C_, bank_G_, bank_sink_K_, bank_rated_W_, bank_knee_K_, bank_max_K_;
};

// The bank's protection applied to the held input u at the start of a substep (effect 6): the
// input the tether sees, whether the derating changed it, and the bank's power I^2 Res_u at s
// (held over the substep). With effect 6 off: {u, false, I^2 Res_u}.
struct BankInput {
  ResistorInput applied;
  bool derated;
  double power_W;
};
BankInput bank_input(const Physics& ph, const Thermal& th, double t_s, const TruthState& s,
                     const ResistorInput& u);

// Electrical values of the truth with its thermal state: Res_i = thermal.res_i_ohm(T).
// Equals ph.electrical(t, x, u) when effect 4 is off.
Electrical truth_electrical(const Physics& ph, const Thermal& th, double t_s,
                            const TruthState& s, const ResistorInput& u);

// Time derivative of the truth state: Eq. 9 with the conductance 1/(Res_u + Res_i(T)) and the
// tether's dT/dt (bank_K's derivative is 0 here: the bank is advanced exactly per substep,
// Thermal::bank_after). With effect 4 off: {ph.derivatives(t, x, u), 0, 0}.
TruthState truth_derivatives(const Physics& ph, const Thermal& th, double t_s,
                             const TruthState& s, const ResistorInput& u);

// One fixed RK4 step (Boost.Odeint runge_kutta4) of (theta2, theta2dot, T_tether), input held.
// With effect 4 off it is rk4_step() on x bit for bit, the temperatures unchanged.
TruthState truth_rk4_step(const Physics& ph, const Thermal& th, double t_s, const TruthState& s,
                          const ResistorInput& u, double dt_s);

// One substep of the truth with its thermal states, the one sequence Plant::step and
// simulate_maneuver both run: the bank's protection applied to the held input at the start
// (bank_input), truth_rk4_step of (theta2, theta2dot, T_tether) with the applied input, then the
// bank's exact update at the bank's power (Thermal::bank_after; effect 6 only). `bank` is the
// bank_input of the substep. With both effects off it is rk4_step() on x bit for bit.
struct TruthStep {
  TruthState s;
  BankInput bank;
};
TruthStep truth_step(const Physics& ph, const Thermal& th, double t_s, const TruthState& s,
                     const ResistorInput& u, double dt_s);

}  // namespace tether
