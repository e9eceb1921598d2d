#include "common/physics.hpp"

#include <array>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <cmath>
#include <limits>
#include <numbers>

namespace tether {

namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;
}

double wrap_angle_rad(double a) {
  double w = std::remainder(a, kTwoPi);  // [-pi, pi]
  if (w <= -std::numbers::pi) w += kTwoPi;
  return w;
}

Physics::Physics(const Params& p) : p_(p), d_(derive(p)) {
  circular_ = !(p_.orbit.eccentricity > 0.0);
  inertia_ = d_.mass_kg * p_.tether.length_m * p_.tether.length_m / 3.0;
  const double a = p_.orbit.radius_m;
  const double e = circular_ ? 0.0 : p_.orbit.eccentricity;
  mean_motion_ = std::sqrt(p_.orbit.gm_m3_s2 / (a * a * a));
  p_semi_ = a * (1.0 - e * e);
  h_ = std::sqrt(p_.orbit.gm_m3_s2 * p_semi_);
  field_k_ = p_.field.mu0_over_4pi_T_m_A * p_.field.dipole_moment_A_m2;
  const double L = p_.tether.length_m;
  k_arm_ = d_.mass_kg * 0.5 * L / inertia_;
  k_grav_ = p_.orbit.gm_m3_s2 * d_.mass_kg / inertia_;
  k_force_ = L * L * L / (2.0 * inertia_);
  circ_ = OrbitState{a, 0.0, 0.0, 0.0, mean_motion_, 0.0, d_.field_T};
}

OrbitState Physics::orbit(double t_s) const {
  const double a = p_.orbit.radius_m;
  if (circular_) {
    return OrbitState{a, 0.0, 0.0, mean_motion_ * t_s, mean_motion_, 0.0, d_.field_T};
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
  return OrbitState{r,  rdot, rddot, nu + kTwoPi * revolutions, th1dot, th1ddot,
                    field_k_ / (r * r * r)};
}

namespace {
// Bracket of Eq. 2/3: -rdot sin + r theta1dot cos + L/2 (theta1dot + theta2dot).
inline double emf_bracket(const OrbitState& o, double s, double c, double L, double rate) {
  return -o.r_dot_m_s * s + o.r_m * o.theta1_dot_rad_s * c +
         0.5 * L * (o.theta1_dot_rad_s + rate);
}
}  // namespace

Electrical Physics::electrical(double t_s, const TetherState& x, const ResistorInput& u) const {
  const OrbitState o = orbit(t_s);
  const double L = p_.tether.length_m;
  const double emf = o.field_T * L * emf_bracket(o, std::sin(x.theta_rad), std::cos(x.theta_rad), L,
                                                 x.rate_rad_s);
  if (u.open_circuit) {
    return Electrical{emf, 0.0, 0.0, std::numeric_limits<double>::infinity()};
  }
  const double res = u.res_u_ohm + d_.res_i_ohm;
  const double current = emf / res;
  return Electrical{emf, current, current * current * res, res};
}

double Physics::force_N(double t_s, const TetherState& x, const ResistorInput& u) const {
  if (u.open_circuit) return 0.0;
  const OrbitState o = orbit(t_s);
  const double L = p_.tether.length_m;
  const double bracket = emf_bracket(o, std::sin(x.theta_rad), std::cos(x.theta_rad), L,
                                     x.rate_rad_s);
  return o.field_T * o.field_T * L * L / (u.res_u_ohm + d_.res_i_ohm) * bracket;
}

double Physics::generalized_force_N_m(double t_s, const TetherState& x,
                                      const ResistorInput& u) const {
  return -force_N(t_s, x, u) * p_.tether.length_m / 2.0;
}

TetherState Physics::eq9(const OrbitState& o, double theta, double rate, double inv_res) const {
  const double s = std::sin(theta);
  const double c = std::cos(theta);
  const double L = p_.tether.length_m;
  const double inv_r = 1.0 / o.r_m;
  const double lr = L * inv_r;
  // Eq. 9 divided by the inertia m_c L^2/3: k_arm = m_c (L/2) / I, k_grav = GM m_c / I.
  double acc = k_arm_ * (s * (o.r_ddot_m_s2 - o.r_m * o.theta1_dot_rad_s * o.theta1_dot_rad_s) -
                         c * (o.r_m * o.theta1_ddot_rad_s2 + 2.0 * o.r_dot_m_s * o.theta1_dot_rad_s)) -
               o.theta1_ddot_rad_s2 + k_grav_ * s * inv_r * (0.5 * lr - lr * lr * c);
  // F_theta2 / I = -(B^2 L^3 / (2 Res I)) [bracket]  (Eqs. 3, 5)
  acc -= o.field_T * o.field_T * k_force_ * inv_res * emf_bracket(o, s, c, L, rate);
  return TetherState{rate, acc};
}

TetherState Physics::derivatives(double t_s, const TetherState& x, const ResistorInput& u) const {
  const double inv_res = u.open_circuit ? 0.0 : 1.0 / (u.res_u_ohm + d_.res_i_ohm);
  if (circular_) return eq9(circ_, x.theta_rad, x.rate_rad_s, inv_res);  // orbit(t) minus theta1
  return eq9(orbit(t_s), x.theta_rad, x.rate_rad_s, inv_res);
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
  using State = std::array<double, 2>;
  boost::numeric::odeint::runge_kutta4<State> stepper;
  State y{x.theta_rad, x.rate_rad_s};
  auto rhs = [&ph, &u](const State& s, State& dsdt, double t) {
    const TetherState d = ph.derivatives(t, TetherState{s[0], s[1]}, u);  // Eq. 9
    dsdt[0] = d.theta_rad;
    dsdt[1] = d.rate_rad_s;
  };
  stepper.do_step(rhs, y, t_s, dt_s);
  return TetherState{y[0], y[1]};
}

}  // namespace tether
