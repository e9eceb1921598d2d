#include "common/physics.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include "common/oml.hpp"

namespace tether {

namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;
using physics_detail::emf_bracket;
}

double wrap_angle_remainder_rad(double a) {
  double w = std::remainder(a, kTwoPi);  // [-pi, pi]
  if (w <= -std::numbers::pi) w += kTwoPi;
  return w;
}

Physics::Physics(const Params& p) : p_(p), d_(derive(p)), dip_(p.field) {
  circular_ = !(p_.orbit.eccentricity > 0.0);
  tilt_ = p_.field.tilted_dipole != 0;
  oml_ = p_.field.oml != 0;
  fast_circle_ = circular_ && !(tilt_ && dip_.offset()) && !oml_;
  oml_k_per_ne_ = oml_k_A_per_m_sqrtV(1.0, 2.0 * std::sqrt(std::numbers::pi * p_.tether.area_m2));
  sun_rad_ = p_.field.sun_longitude_deg * std::numbers::pi / 180.0;
  inertia_ = d_.mass_kg * p_.tether.length_m * p_.tether.length_m / 3.0;
  const double tip = p_.tether.tip_mass_kg;
  if (tip > 0.0) inertia_ += tip * p_.tether.length_m * p_.tether.length_m;
  plasma_rad_s_ = p_.field.corotating_plasma != 0 ? p_.field.earth_rotation_rad_s : 0.0;
  const double a = p_.orbit.radius_m;
  const double e = circular_ ? 0.0 : p_.orbit.eccentricity;
  mean_motion_ = std::sqrt(p_.orbit.gm_m3_s2 / (a * a * a));
  p_semi_ = a * (1.0 - e * e);
  h_ = std::sqrt(p_.orbit.gm_m3_s2 * p_semi_);
  field_k_ = p_.field.mu0_over_4pi_T_m_A * p_.field.dipole_moment_A_m2;
  const double L = p_.tether.length_m;
  k_arm_ = (d_.mass_kg * 0.5 * L + tip * L) / inertia_;
  k_grav_ = p_.orbit.gm_m3_s2 * d_.mass_kg / inertia_;
  g1_ = tip > 0.0 ? 0.5 + tip / d_.mass_kg : 0.5;
  g2_ = tip > 0.0 ? 1.0 + 3.0 * tip / d_.mass_kg : 1.0;
  if (tip > 0.0) ed_rate_scale_ = d_.mass_kg * L * L / 3.0 / inertia_;
  ed_rest_scale_ = ed_rate_scale_;
  if (plasma_rad_s_ != 0.0) ed_rest_scale_ *= 1.0 - plasma_rad_s_ / d_.omega_rad_s;
  k_force_ = L * L * L / (2.0 * inertia_);
  circ_ = OrbitState{a, 0.0, 0.0, 0.0, mean_motion_, 0.0, d_.field_T};
  circ_inv_r_ = 1.0 / a;
  if (tilt_) {  // effect 3: B_n = B cos(tilt) for the centred dipole (common/field.hpp)
    circ_.field_T = dip_.normal_T(0.0, 0.0, a);
    const double c2 = dip_.cos_tilt() * dip_.cos_tilt();
    ed_rate_scale_ *= c2;
    ed_rest_scale_ *= c2;
  }
}

Physics model_physics(const Params& p) { return Physics(model_params(p)); }

Physics truth_physics(const Params& p) { return Physics(p); }

std::vector<std::string> truth_effects(const Params& p) {
  std::vector<std::string> out;
  if (p.orbit.eccentricity > 0.0) out.emplace_back("elliptic_orbit");
  if (p.field.corotating_plasma != 0) out.emplace_back("corotating_plasma");
  if (p.field.tilted_dipole != 0) {
    out.emplace_back("tilted_dipole");
    if (p.field.dipole_offset_x_m != 0.0 || p.field.dipole_offset_y_m != 0.0 ||
        p.field.dipole_offset_z_m != 0.0) {
      out.emplace_back("dipole_offset");
    }
  }
  if (p.field.oml != 0) out.emplace_back("oml_current");
  if (p.tether.tip_mass_kg > 0.0) out.emplace_back("tip_mass");
  if (p.tether.thermal != 0) out.emplace_back("tether_temperature");
  if (p.actuator.bank_thermal != 0) out.emplace_back("bank_heat");
  return out;
}

OrbitState Physics::orbit(double t_s) const {
  const double a = p_.orbit.radius_m;
  if (circular_) {
    const double th1 = mean_motion_ * t_s;
    return OrbitState{a,  0.0, 0.0, th1, mean_motion_, 0.0,
                      tilt_ ? dip_.normal_T(t_s, th1, a) : d_.field_T};
  }
  const double e = p_.orbit.eccentricity;
  const double gm = p_.orbit.gm_m3_s2;
  const double mean_total = mean_motion_ * t_s;
  const double m = wrap_angle_rad(mean_total);
  const double revolutions = std::round((mean_total - m) / kTwoPi);
  // Kepler's equation M = E - e sin E by Newton iteration.
  double E = (e < 0.8) ? m : std::numbers::pi;
  for (int i = 0; i < 60; ++i) {
    const double f = E - e * std::sin(E) - m;
    const double step = f / (1.0 - e * std::cos(E));
    E -= step;
    if (std::abs(step) < 1e-15) break;
  }
  const double nu = 2.0 * std::atan2(std::sqrt(1.0 + e) * std::sin(0.5 * E),
                                     std::sqrt(1.0 - e) * std::cos(0.5 * E));
  const double r = a * (1.0 - e * std::cos(E));
  const double th1dot = h_ / (r * r);
  const double rdot = gm / h_ * e * std::sin(nu);
  const double rddot = h_ * h_ / (r * r * r) - gm / (r * r);
  const double th1ddot = -2.0 * rdot * th1dot / r;
  const double th1 = nu + kTwoPi * revolutions;
  return OrbitState{r,  rdot, rddot, th1, th1dot, th1ddot,
                    tilt_ ? dip_.normal_T(t_s, th1, r) : field_k_ / (r * r * r)};
}

OmlProfile Physics::oml(const OrbitState& o, double emf_V, double res_u_ohm) const {
  const double n_e = electron_density_m3(o.theta1_rad, sun_rad_, p_.field.ne_day_m3,
                                         p_.field.ne_night_m3, p_.field.terminator_width);
  return oml_profile(emf_V, p_.tether.length_m, d_.res_i_ohm, res_u_ohm > 0.0 ? res_u_ohm : 0.0,
                     oml_k_per_ne_ * n_e);
}

Electrical Physics::electrical(double t_s, const TetherState& x, const ResistorInput& u) const {
  const OrbitState o = orbit(t_s);
  const double L = p_.tether.length_m;
  const double emf = o.field_T * L * emf_bracket(o, std::sin(x.theta_rad), std::cos(x.theta_rad), L,
                                                 x.rate_rad_s, plasma_rad_s_);
  if (u.open_circuit) {
    return Electrical{emf, 0.0, 0.0, std::numeric_limits<double>::infinity()};
  }
  const double res = u.res_u_ohm + d_.res_i_ohm;
  if (oml_) {
    const OmlProfile pr = oml(o, emf, u.res_u_ohm);
    return Electrical{emf, pr.load_current_A, pr.power_W, res};
  }
  const double current = emf / res;
  return Electrical{emf, current, current * current * res, res};
}

double Physics::force_N(double t_s, const TetherState& x, const ResistorInput& u) const {
  if (u.open_circuit) return 0.0;
  const OrbitState o = orbit(t_s);
  const double L = p_.tether.length_m;
  const double bracket = emf_bracket(o, std::sin(x.theta_rad), std::cos(x.theta_rad), L,
                                     x.rate_rad_s, plasma_rad_s_);
  if (oml_) return o.field_T * oml(o, o.field_T * L * bracket, u.res_u_ohm).integral_A_m;
  return o.field_T * o.field_T * L * L / (u.res_u_ohm + d_.res_i_ohm) * bracket;
}

double Physics::generalized_force_N_m(double t_s, const TetherState& x,
                                      const ResistorInput& u) const {
  if (oml_ && !u.open_circuit) {
    const OrbitState o = orbit(t_s);
    const double L = p_.tether.length_m;
    const double emf = o.field_T * L * emf_bracket(o, std::sin(x.theta_rad),
                                                   std::cos(x.theta_rad), L, x.rate_rad_s,
                                                   plasma_rad_s_);
    return -o.field_T * oml(o, emf, u.res_u_ohm).moment_A_m2;
  }
  return -force_N(t_s, x, u) * p_.tether.length_m / 2.0;
}

Physics::DerivativesEmf Physics::derivatives_and_emf(const OrbitState& o, const TetherState& x,
                                                     double conductance_S) const {
  const double s = std::sin(x.theta_rad);
  const double c = std::cos(x.theta_rad);
  const double L = p_.tether.length_m;
  const double emf = o.field_T * L * emf_bracket(o, s, c, L, x.rate_rad_s, plasma_rad_s_);
  if (fast_circle_) return {eq9(circ_, circ_inv_r_, s, c, x.rate_rad_s, conductance_S), emf};
  return {eq9(o, 1.0 / o.r_m, s, c, x.rate_rad_s, conductance_S), emf};
}

TetherState Physics::derivatives(double t_s, const TetherState& x, const ResistorInput& u) const {
  return derivatives_conductance(t_s, x,
                                 u.open_circuit ? 0.0 : 1.0 / (u.res_u_ohm + d_.res_i_ohm));
}

TetherState Physics::derivatives_circular(const TetherState& x, const ResistorInput& u) const {
  const double L = p_.tether.length_m;
  const double m = d_.mass_kg;
  const double w = d_.omega_rad_s;
  const double r = p_.orbit.radius_m;
  const double B = d_.field_T;
  const double s = std::sin(x.theta_rad);
  const double c = std::cos(x.theta_rad);
  double rhs = -m * L * L * w * w * s * c;
  if (!u.open_circuit) {
    const double res = u.res_u_ohm + d_.res_i_ohm;
    rhs -= B * B * L * L * L / (2.0 * res) * (r * w * c + 0.5 * L * (w + x.rate_rad_s));
  }
  return TetherState{x.rate_rad_s, rhs / (m * L * L / 3.0)};
}

double Physics::libration_energy(const TetherState& x) const {
  const double w = d_.omega_rad_s;
  const double s = std::sin(x.theta_rad);
  return 0.5 * x.rate_rad_s * x.rate_rad_s + 1.5 * w * w * s * s;
}

TetherState rk4_step(const Physics& ph, double t_s, const TetherState& x, const ResistorInput& u,
                     double dt_s) {
  const double g = u.open_circuit ? 0.0 : 1.0 / (u.res_u_ohm + ph.derived().res_i_ohm);
  // sin/cos at a reference angle; nearby stage angles by the addition theorem.
  double th_ref = x.theta_rad;
  double s_ref = std::sin(th_ref);
  double c_ref = std::cos(th_ref);
  double t_orbit = std::numeric_limits<double>::quiet_NaN();
  OrbitState orb{};
  // One stage: Eq. 9 at (theta, rate, t); returns theta2ddot (theta2dot is the rate itself).
  auto acc = [&](double theta, double rate, double t) {
    double s;
    double c;
    sincos_from_reference(theta, th_ref, s_ref, c_ref, s, c);
    if (ph.fast_circle_) return ph.eq9(ph.circ_, ph.circ_inv_r_, s, c, rate, g).rate_rad_s;
    if (t != t_orbit) {  // stages 2 and 3 share t + h/2: one Kepler solve for both
      t_orbit = t;
      orb = ph.orbit(t);
    }
    return ph.eq9(orb, 1.0 / orb.r_m, s, c, rate, g).rate_rad_s;
  };
  // Boost.Odeint's runge_kutta4 (explicit_generic_rk, array_algebra, default_operations)
  // written out with the same operations in the same order, zero coefficients included, so the
  // result is bit for bit that of runge_kutta4<std::array<double, 2>>::do_step: stage states
  // 1.0 x + (a_i dt) k_1 + ..., stage times t + c_i dt, x_out = 1.0 x + (b_1 dt) k_1 + ... .
  constexpr double a1 = 1.0 / 2.0, b16 = 1.0 / 6.0, b13 = 1.0 / 3.0, c12 = 1.0 / 2.0;
  const double x0 = x.theta_rad, v0 = x.rate_rad_s;
  const double k1x = v0, k1v = acc(x0, v0, t_s);
  const double h1 = a1 * dt_s;
  const double x2 = 1.0 * x0 + h1 * k1x, v2 = 1.0 * v0 + h1 * k1v;
  const double tm = t_s + c12 * dt_s;
  const double k2x = v2, k2v = acc(x2, v2, tm);
  const double z = 0.0 * dt_s;
  const double x3 = 1.0 * x0 + z * k1x + h1 * k2x, v3 = 1.0 * v0 + z * k1v + h1 * k2v;
  const double k3x = v3, k3v = acc(x3, v3, tm);
  const double h3 = 1.0 * dt_s;
  const double x4 = 1.0 * x0 + z * k1x + z * k2x + h3 * k3x;
  const double v4 = 1.0 * v0 + z * k1v + z * k2v + h3 * k3v;
  const double k4x = v4, k4v = acc(x4, v4, t_s + 1.0 * dt_s);
  const double w1 = b16 * dt_s, w2 = b13 * dt_s;
  return TetherState{1.0 * x0 + w1 * k1x + w2 * k2x + w2 * k3x + w1 * k4x,
                     1.0 * v0 + w1 * k1v + w2 * k2v + w2 * k3v + w1 * k4v};
}

}  // namespace tether
