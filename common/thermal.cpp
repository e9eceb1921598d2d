#include "common/thermal.hpp"

#include <algorithm>
#include <array>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <cmath>
#include <limits>
#include <numbers>

namespace tether {

Thermal::Thermal(const Params& p) {
  tether_on_ = p.tether.thermal != 0;
  bank_on_ = p.actuator.bank_thermal != 0;
  const double L = p.tether.length_m;
  res_i0_ohm_ = p.tether.resistivity_ohm_m * L / p.tether.area_m2;
  alpha_T_ = p.tether.resistivity_temp_coeff_per_K;
  T0_ = p.tether.resistivity_ref_K;
  diameter_ = 2.0 * std::sqrt(p.tether.area_m2 / std::numbers::pi);
  heat_capacity_ = p.tether.density_kg_m3 * p.tether.area_m2 * L * p.tether.specific_heat_J_kg_K;
  const double dl = diameter_ * L;
  k_sun_ = p.tether.absorptivity * p.orbit.solar_constant_W_m2 * dl;
  k_albedo_ = k_sun_ * p.orbit.albedo;
  k_ir_ = p.tether.emissivity * p.orbit.earth_ir_W_m2 * dl;
  k_rad_ = p.tether.emissivity * kStefanBoltzmann_W_m2_K4 * std::numbers::pi * dl;
  earth_radius_ = p.orbit.earth_radius_m;
  const double lon = p.orbit.sun_longitude_deg * std::numbers::pi / 180.0;
  const double dec = p.orbit.sun_declination_deg * std::numbers::pi / 180.0;
  sun_x_ = std::cos(dec) * std::cos(lon);
  sun_y_ = std::cos(dec) * std::sin(lon);
  sun_z_ = std::sin(dec);
  init_tether_K_ = p.tether.initial_temp_K;
  init_bank_K_ = p.actuator.bank_initial_K;
  bank_C_ = p.actuator.bank_heat_capacity_J_K;
  bank_G_ = p.actuator.bank_conductance_W_K;
  bank_sink_K_ = p.actuator.bank_sink_K;
  bank_rated_W_ = p.actuator.bank_rated_power_W;
  bank_knee_K_ = p.actuator.bank_derate_start_K;
  bank_max_K_ = p.actuator.bank_max_K;
}

ThermalState Thermal::initial() const { return ThermalState{init_tether_K_, init_bank_K_}; }

double Thermal::res_i_ohm(double tether_K) const {
  if (!tether_on_) return res_i0_ohm_;
  return res_i0_ohm_ * std::max(0.05, 1.0 + alpha_T_ * (tether_K - T0_));
}

SunView Thermal::sun_view(const OrbitState& o) const {
  const double cx = std::cos(o.theta1_rad);
  const double sy = std::sin(o.theta1_rad);
  const double cos_z = cx * sun_x_ + sy * sun_y_;  // r_hat . s_hat (r_hat in the orbit plane)
  const double along = o.r_m * cos_z;
  const double perp2 = o.r_m * o.r_m - along * along;
  const bool shadow = along < 0.0 && perp2 < earth_radius_ * earth_radius_;
  const double f = earth_radius_ / o.r_m;
  return SunView{shadow ? 0.0 : 1.0, cos_z, f * f};
}

double Thermal::environment_W(const SunView& v) const {
  return v.sunlit * (k_sun_ + k_albedo_ * v.view_factor * std::max(0.0, v.cos_zenith)) +
         k_ir_ * v.view_factor;
}

double Thermal::radiated_W(double tether_K) const {
  const double t2 = tether_K * tether_K;
  return k_rad_ * t2 * t2;
}

double Thermal::tether_dT_dt(const SunView& v, double tether_K, double joule_W) const {
  return (environment_W(v) + joule_W - radiated_W(tether_K)) / heat_capacity_;
}

double Thermal::bank_allowed_W(double bank_K) const {
  if (bank_K <= bank_knee_K_) return bank_rated_W_;
  if (bank_K >= bank_max_K_) return 0.0;
  return bank_rated_W_ * (bank_max_K_ - bank_K) / (bank_max_K_ - bank_knee_K_);
}

double Thermal::bank_limit_ohm(double emf_V, double res_i_ohm, double allowed_W, double res_u_ohm,
                               double res_u_max_ohm) {
  const double e2 = emf_V * emf_V;
  const double total = res_u_ohm + res_i_ohm;
  const double p = e2 * res_u_ohm / (total * total);
  if (!(p > allowed_W)) return res_u_ohm;
  if (!(allowed_W > 0.0)) return std::numeric_limits<double>::infinity();
  // P_a R^2 + (2 P_a Res_i - emf^2) R + P_a Res_i^2 = 0, larger root; disc = emf^2 (emf^2 - 4 P_a Res_i)
  const double b = 2.0 * allowed_W * res_i_ohm - e2;
  const double disc = std::max(0.0, e2 * (e2 - 4.0 * allowed_W * res_i_ohm));
  const double r = (-b + std::sqrt(disc)) / (2.0 * allowed_W);
  return r > res_u_max_ohm ? std::numeric_limits<double>::infinity() : std::max(r, res_u_ohm);
}

double Thermal::bank_after(double bank_K, double power_W, double h_s) const {
  const double t_inf = bank_sink_K_ + power_W / bank_G_;
  return t_inf + (bank_K - t_inf) * std::exp(-bank_G_ * h_s / bank_C_);
}

Electrical truth_electrical(const Physics& ph, const Thermal& th, double t_s, const TruthState& s,
                            const ResistorInput& u) {
  if (!th.tether_on()) return ph.electrical(t_s, s.x, u);
  Electrical e = ph.electrical(t_s, s.x, ResistorInput{true, 0.0});
  if (u.open_circuit) return e;
  const double res = u.res_u_ohm + th.res_i_ohm(s.th.tether_K);
  e.current_A = e.emf_V / res;
  e.power_W = e.current_A * e.current_A * res;
  e.res_total_ohm = res;
  return e;
}

BankInput bank_input(const Physics& ph, const Thermal& th, double t_s, const TruthState& s,
                     const ResistorInput& u) {
  BankInput b{u, false, 0.0};
  const Electrical e0 = truth_electrical(ph, th, t_s, s, ResistorInput{true, 0.0});
  if (th.bank_on() && !u.open_circuit) {
    const double r =
        Thermal::bank_limit_ohm(e0.emf_V, th.res_i_ohm(s.th.tether_K),
                                th.bank_allowed_W(s.th.bank_K), u.res_u_ohm,
                                ph.params().actuator.res_u_max_ohm);
    if (r != u.res_u_ohm) {
      b.derated = true;
      b.applied = std::isinf(r) ? ResistorInput{true, u.res_u_ohm} : ResistorInput{false, r};
    }
  }
  if (!b.applied.open_circuit) {
    const double i = e0.emf_V / (b.applied.res_u_ohm + th.res_i_ohm(s.th.tether_K));
    b.power_W = i * i * b.applied.res_u_ohm;
  }
  return b;
}

TruthState truth_derivatives(const Physics& ph, const Thermal& th, double t_s, const TruthState& s,
                             const ResistorInput& u) {
  if (!th.tether_on()) return TruthState{ph.derivatives(t_s, s.x, u), ThermalState{0.0, 0.0}};
  const double res_i = th.res_i_ohm(s.th.tether_K);
  const double g = u.open_circuit ? 0.0 : 1.0 / (u.res_u_ohm + res_i);
  // One orbit evaluation and one sin/cos for Eq. 9, the emf and the sun view.
  const OrbitState o = ph.orbit(t_s);
  const Physics::DerivativesEmf de = ph.derivatives_and_emf(o, s.x, g);
  const double current = de.emf_V * g;
  const SunView v = th.sun_view(o);
  const double dT = th.tether_dT_dt(v, s.th.tether_K, current * current * res_i);
  return TruthState{de.d, ThermalState{dT, 0.0}};
}

TruthState truth_rk4_step(const Physics& ph, const Thermal& th, double t_s, const TruthState& s,
                          const ResistorInput& u, double dt_s) {
  if (!th.tether_on()) return TruthState{rk4_step(ph, t_s, s.x, u, dt_s), s.th};
  using State = std::array<double, 3>;
  boost::numeric::odeint::runge_kutta4<State> stepper;
  State y{s.x.theta_rad, s.x.rate_rad_s, s.th.tether_K};
  const double bank_K = s.th.bank_K;
  auto rhs = [&](const State& st, State& dsdt, double t) {
    const TruthState d = truth_derivatives(
        ph, th, t, TruthState{TetherState{st[0], st[1]}, ThermalState{st[2], bank_K}}, u);
    dsdt[0] = d.x.theta_rad;
    dsdt[1] = d.x.rate_rad_s;
    dsdt[2] = d.th.tether_K;
  };
  stepper.do_step(rhs, y, t_s, dt_s);
  return TruthState{TetherState{y[0], y[1]}, ThermalState{y[2], bank_K}};
}

}  // namespace tether

namespace tether {

TruthStep truth_step(const Physics& ph, const Thermal& th, double t_s, const TruthState& s,
                     const ResistorInput& u, double dt_s) {
  TruthStep r{s, bank_input(ph, th, t_s, s, u)};
  r.s = truth_rk4_step(ph, th, t_s, s, r.bank.applied, dt_s);
  if (th.bank_on()) r.s.th.bank_K = th.bank_after(r.s.th.bank_K, r.bank.power_W, dt_s);
  return r;
}

}  // namespace tether
