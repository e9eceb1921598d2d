#include "common/oml.hpp"

#include <algorithm>
#include <boost/math/quadrature/gauss.hpp>
#include <boost/math/tools/toms748_solve.hpp>
#include <cmath>
#include <cstdint>
#include <numbers>

namespace tether {

double oml_k_A_per_m_sqrtV(double n_e_m3, double perimeter_m) {
  return kElementaryCharge_C * n_e_m3 * perimeter_m / std::numbers::pi *
         std::sqrt(2.0 * kElementaryCharge_C / kElectronMass_kg);
}

double electron_density_m3(double theta1_rad, double sun_longitude_rad, double n_day_m3,
                           double n_night_m3, double terminator_width) {
  const double cos_chi = std::cos(theta1_rad - sun_longitude_rad);
  return n_night_m3 + (n_day_m3 - n_night_m3) * 0.5 * (1.0 + std::tanh(cos_chi / terminator_width));
}

namespace {
// Along the anodic segment the first integral of (dI/dxi, dDelta/dxi),
//     g I^2 / 2 - E I = (2/3) k (Delta^1.5 - Delta0^1.5)     (g = Res_i / L),
// gives I explicitly; with Delta = Delta0 u^2 (u from 1 at the anode to 0 where the bias
// crosses zero) everything is smooth in u: I(u) = 2 c / (E + sqrt(E^2 - 2 g c)),
// c = (2/3) k Delta0^1.5 (1 - u^3), and dxi/du = -2 Delta0 u / (E - g I).
// The drop rate E - g I equals sqrt(E^2 - 2 g c), evaluated without cancellation as
// sqrt(disc0 + 2 g c0 u^3), disc0 = E^2 - 2 g c0 (0 when the current reaches E / g).
struct Anodic {
  double e, g, d0, c0, disc0;  // c0 = (2/3) k Delta0^1.5
  double disc(double u) const { return disc0 + 2.0 * g * c0 * u * u * u; }
  double current(double u) const {
    const double c = c0 * (1.0 - u * u * u);
    return 2.0 * c / (e + std::sqrt(disc(u)));
  }
  double dxi_du(double u) const { return 2.0 * d0 * u / std::sqrt(disc(u)); }  // |dxi/du|
  // In w = sqrt(u) (u = w^2) the integrand stays finite also when the current reaches E / g
  // at the segment's end (then e - g I ~ u^1.5 there).
  double dxi_dw(double w) const {
    w = std::max(w, 1e-9);
    return dxi_du(w * w) * 2.0 * w;
  }
};

// Length of the anodic segment (Gauss-Legendre in u) and the current where it ends.
void anodic_end(const Anodic& a, double& xi_b, double& i_b) {
  xi_b = boost::math::quadrature::gauss<double, 10>::integrate([&](double w) { return a.dxi_dw(w); },
                                                               0.0, 1.0);
  i_b = a.current(0.0);
}
}  // namespace

OmlProfile oml_profile(double emf_V, double length_m, double res_i_ohm, double res_u_ohm,
                       double k_oml, int n_steps) {
  const double e = std::abs(emf_V) / length_m;
  if (!(e > 0.0) || !(k_oml > 0.0)) return OmlProfile{};
  const double g = res_i_ohm / length_m;  // 1 / (sigma A)
  const double L = length_m;
  auto make = [&](double d0) {
    const double c0 = 2.0 / 3.0 * k_oml * d0 * std::sqrt(d0);
    return Anodic{e, g, d0, c0, std::max(e * e - 2.0 * g * c0, 0.0)};
  };
  // Beyond the anodic segment I is constant and the bias falls at E - g I_B to
  // Delta(L) = -(E - g I_B)(L - xi_B), which the load sets to -I_B Res_u: the segment ends at
  // xi_B = L - I_B Res_u / (E - g I_B). Residual: that length minus the segment's, falling with
  // the bias.
  auto residual = [&](double d0) {
    double xi_b, i_b;
    anodic_end(make(d0), xi_b, i_b);
    const double drop = e - g * i_b;
    if (!(drop > 0.0)) return res_u_ohm > 0.0 ? -L : L - xi_b;
    return L - xi_b - i_b * res_u_ohm / drop;
  };
  // The anodic bias is below E L and below the bias whose current would reach E / g.
  double hi = e * L;
  if (g > 0.0) hi = std::min(hi, std::pow(0.75 * e * e / (g * k_oml), 2.0 / 3.0));
  const double f_hi = residual(hi);
  double d0 = hi;
  if (f_hi < 0.0) {  // residual(0+) = L > 0
    std::uintmax_t iters = 80;
    const auto [lo_x, hi_x] = boost::math::tools::toms748_solve(
        residual, 0.0, hi, L, f_hi, boost::math::tools::eps_tolerance<double>(32), iters);
    d0 = 0.5 * (lo_x + hi_x);
  }
  // The profile: RK4 in v = 1 - w for (xi, int I, int xi I, int I^2) over the anodic segment.
  const Anodic a = make(d0);
  double xi = 0.0, j = 0.0, m = 0.0, q = 0.0;
  const double h = 1.0 / n_steps;
  auto rates = [&](double w, double x, double out[4]) {
    const double i = a.current(w * w), dx = a.dxi_dw(w);
    out[0] = dx;
    out[1] = i * dx;
    out[2] = x * i * dx;
    out[3] = i * i * dx;
  };
  for (int step = 0; step < n_steps; ++step) {
    const double u = 1.0 - step * h;
    double k1[4], k2[4], k3[4], k4[4];
    rates(u, xi, k1);
    rates(u - 0.5 * h, xi + 0.5 * h * k1[0], k2);
    rates(u - 0.5 * h, xi + 0.5 * h * k2[0], k3);
    rates(u - h, xi + h * k3[0], k4);
    xi += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]);
    j += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]);
    m += h / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]);
    q += h / 6.0 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]);
  }
  const double xi_b = std::min(xi, L);
  const double i_b = a.current(0.0);
  j += i_b * (L - xi_b);
  m += i_b * 0.5 * (L * L - xi_b * xi_b);
  q += i_b * i_b * (L - xi_b);
  const double sign = emf_V > 0.0 ? 1.0 : -1.0;
  // About the pin: the anode is the tip for emf > 0 (s = L - xi), the pin for emf < 0 (s = xi).
  const double m_pin = emf_V > 0.0 ? L * j - m : m;
  return OmlProfile{sign * i_b, sign * j, sign * m_pin, i_b * i_b * res_u_ohm + g * q, xi_b, d0};
}

}  // namespace tether
