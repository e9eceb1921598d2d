#include "common/control.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace tether {

ControlOutput control_law(const Physics& ph, double t_s, const TetherState& sensed,
                          double target_rad, const ControlGains& g) {
  const OrbitState o = ph.orbit(t_s);
  const Derived& d = ph.derived();
  const double L = ph.params().tether.length_m;
  const double b2 = o.field_T * o.field_T;
  const double s = std::sin(sensed.theta_rad);
  const double c = std::cos(sensed.theta_rad);
  const double e = wrap_angle_rad(sensed.theta_rad - target_rad);
  ControlOutput out{};
  if (ph.circular()) {  // Eq. 13 exactly as the paper writes it
    out.term1 = 3.0 * b2 * L / (2.0 * d.mass_kg) * o.r_m * o.theta1_dot_rad_s *
                (c + L / (2.0 * o.r_m));
    out.term4 = -3.0 * o.theta1_dot_rad_s * o.theta1_dot_rad_s * s * c;
  } else {  // the exact feedback-linearizing law for Eq. 9 (see the header)
    const double k_emf = 3.0 * b2 * L / (2.0 * d.mass_kg);  // 3 B^2 L / (2 m_c)
    out.term1 = k_emf * (o.r_m * o.theta1_dot_rad_s * (c + L / (2.0 * o.r_m)) - o.r_dot_m_s * s);
    const double gm = ph.params().orbit.gm_m3_s2;
    const double inv_r = 1.0 / o.r_m;
    const double gm_r2 = gm * inv_r * inv_r;
    out.term4 = 3.0 / (2.0 * L) *
                    (s * (o.r_ddot_m_s2 - o.r_m * o.theta1_dot_rad_s * o.theta1_dot_rad_s + gm_r2) -
                     c * (o.r_m * o.theta1_ddot_rad_s2 + 2.0 * o.r_dot_m_s * o.theta1_dot_rad_s)) -
                o.theta1_ddot_rad_s2 - 3.0 * gm_r2 * inv_r * s * c;
  }
  out.term2 = 3.0 * b2 * L * L / (4.0 * d.mass_kg) * sensed.rate_rad_s;
  out.term3 = g.k1_per_s * sensed.rate_rad_s + g.k2_per_s2 * e;
  const double num = out.term1 + out.term2;
  const double den = out.term3 + out.term4;
  map_total_resistance(num / den, d.res_i_ohm, ph.params().actuator.res_u_max_ohm, out);
  return out;
}

void map_total_resistance(double total_ohm, double res_i_ohm, double max_ohm, ControlOutput& out) {
  const double u = total_ohm - res_i_ohm;
  out.res_u_unclamped_ohm = u;
  if (!std::isfinite(u) || total_ohm < 0.0) {
    out.command = ResistorInput{true, max_ohm};
    out.saturation = Saturation::OpenCircuit;
  } else if (u < 0.0) {
    out.command = ResistorInput{false, 0.0};
    out.saturation = Saturation::Low;
  } else if (u > max_ohm) {
    out.command = ResistorInput{false, max_ohm};
    out.saturation = Saturation::High;
  } else {
    out.command = ResistorInput{false, u};
    out.saturation = Saturation::None;
  }
}

namespace {

struct Terms {
  double t1, t4;
};
Terms steady_terms(const Physics& ph, double theta) {
  const Derived& d = ph.derived();
  const double L = ph.params().tether.length_m;
  const double r = ph.params().orbit.radius_m;
  const double w = d.omega_rad_s;
  const double b2 = d.field_T * d.field_T;
  return Terms{3.0 * b2 * L / (2.0 * d.mass_kg) * r * w * (std::cos(theta) + L / (2.0 * r)),
               -3.0 * w * w * std::sin(theta) * std::cos(theta)};
}

}  // namespace

GainsReport gains_report(const Physics& ph, double from_rad, double to_rad) {
  GainsReport rep{};
  const double e0 = wrap_angle_rad(from_rad - to_rad);
  const Derived& d = ph.derived();
  const double L = ph.params().tether.length_m;
  const double k2 = 3.0 * d.field_T * d.field_T * L * L / (4.0 * d.mass_kg);
  const Terms a = steady_terms(ph, to_rad + e0);
  const Terms b = steady_terms(ph, to_rad);
  rep.term1_ref = std::min(std::abs(a.t1), std::abs(b.t1));
  rep.term4_ref = std::min(std::abs(a.t4), std::abs(b.t4));
  if (e0 == 0.0) return rep;

  // Sample the analytic critically damped trajectory in tau = wn t (its shape does not depend
  // on wn): term2 = k2 * wn * [-e0 tau exp(-tau)], term3 = wn^2 * [e0 exp(-tau)(1 - tau)].
  constexpr int kSamples = 40000;
  constexpr double kTauMax = 40.0;
  double peak2 = 0.0;  // per wn
  double peak3 = 0.0;  // per wn^2
  rep.min_abs_term1_path = std::numeric_limits<double>::infinity();
  rep.min_abs_term4_path = std::numeric_limits<double>::infinity();
  double prev_t1 = 0.0;
  for (int i = 0; i <= kSamples; ++i) {
    const double tau = kTauMax * i / kSamples;
    const double ex = std::exp(-tau);
    peak2 = std::max(peak2, std::abs(k2 * e0 * tau * ex));
    peak3 = std::max(peak3, std::abs(e0 * ex * (1.0 - tau)));
    const Terms t = steady_terms(ph, to_rad + e0 * (1.0 + tau) * ex);
    rep.min_abs_term1_path = std::min(rep.min_abs_term1_path, std::abs(t.t1));
    rep.min_abs_term4_path = std::min(rep.min_abs_term4_path, std::abs(t.t4));
    if (i > 0 && (t.t1 < 0.0) != (prev_t1 < 0.0)) rep.path_crosses_singular = true;
    prev_t1 = t.t1;
  }
  if (rep.path_crosses_singular) rep.min_abs_term1_path = 0.0;
  rep.wn_max_term2_rad_s = rep.term1_ref / (10.0 * peak2);
  rep.wn_max_term3_rad_s = std::sqrt(rep.term4_ref / (10.0 * peak3));
  rep.wn_max_rad_s = std::min(rep.wn_max_term2_rad_s, rep.wn_max_term3_rad_s);
  return rep;
}

double gains_wn_max(const Physics& ph, double from_rad, double to_rad) {
  return gains_report(ph, from_rad, to_rad).wn_max_rad_s;
}

}  // namespace tether
