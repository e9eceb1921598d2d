#include "common/equilibria.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <boost/math/tools/roots.hpp>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace tether {

const char* to_string(Stability s) {
  switch (s) {
    case Stability::Stable: return "stable";
    case Stability::Unstable: return "unstable";
    case Stability::Marginal: return "marginal";
  }
  return "?";
}

namespace {

constexpr double kPi = std::numbers::pi;

// c = Res_crit / Res (0 in open circuit).
double crit_ratio(const Physics& ph, double res_total_ohm) {
  if (std::isinf(res_total_ohm)) return 0.0;
  return ph.derived().critical_res_ohm * ph.ed_rest_scale() / res_total_ohm;
}

double res_total_checked(const Physics& ph, double res_u_ohm) {
  if (std::isnan(res_u_ohm)) throw std::invalid_argument("equilibria: Res_u is NaN");
  const double res = res_u_ohm + ph.derived().res_i_ohm;
  if (!(res > 0.0)) throw std::invalid_argument("equilibria: Res_u + Res_i must be > 0");
  return res;
}

}  // namespace

Linearization linearize(const Physics& ph, double theta_rad, double res_total_ohm) {
  const Derived& d = ph.derived();
  const double L = ph.params().tether.length_m;
  const double r = ph.params().orbit.radius_m;
  const double w = d.omega_rad_s;
  const double k = std::isinf(res_total_ohm)
                       ? 0.0
                       : 3.0 * d.field_T * d.field_T * L / (2.0 * d.mass_kg * res_total_ohm);
  const double a = -3.0 * w * w * std::cos(2.0 * theta_rad) +
                   k * ph.ed_rest_scale() * r * w * std::sin(theta_rad);
  const double kd = k * ph.ed_rate_scale() * 0.5 * L;
  Eigen::Matrix2d J;
  J << 0.0, 1.0, a, -kd;
  Eigen::EigenSolver<Eigen::Matrix2d> es(J, /*computeEigenvectors=*/false);
  Linearization lin{};
  lin.jacobian = {0.0, 1.0, a, -kd};
  lin.eigenvalues = {es.eigenvalues()(0), es.eigenvalues()(1)};
  // Analytic criterion for a 2x2 Jacobian: trace tr = -k_d, determinant det = -a. det < 0: a
  // saddle (unstable); det > 0 and tr < 0: stable (node or focus); det > 0 and tr = 0: a centre
  // (marginal); det = 0 to rounding (a fold): marginal.
  const double det = -a;
  const double trace = -kd;
  const double det_tol = 1e-12 * (std::abs(3.0 * w * w * std::cos(2.0 * theta_rad)) +
                                  std::abs(k * r * w * std::sin(theta_rad)));
  if (det < -det_tol) {
    lin.stability = Stability::Unstable;
  } else if (det > det_tol && trace < 0.0) {
    lin.stability = Stability::Stable;
  } else if (det > det_tol && trace > 0.0) {
    lin.stability = Stability::Unstable;
  } else {
    lin.stability = Stability::Marginal;
  }
  return lin;
}

std::vector<Equilibrium> equilibria(const Physics& ph, double res_u_ohm) {
  const double res = res_total_checked(ph, res_u_ohm);
  const double c = crit_ratio(ph, res);
  const double l2r = ph.params().tether.length_m / (2.0 * ph.params().orbit.radius_m);
  auto g = [c, l2r](double th) {
    return std::sin(th) * std::cos(th) + c * (std::cos(th) + l2r);
  };

  // Extrema of g: g' = cos 2th - c sin th = 1 - 2 s^2 - c s = 0.
  std::vector<double> crit;
  const double disc = std::sqrt(c * c + 8.0);
  for (double s : {(-c + disc) / 4.0, (-c - disc) / 4.0}) {
    if (s < -1.0 || s > 1.0) continue;
    const double a = std::asin(s);
    crit.push_back(wrap_angle_rad(a));
    crit.push_back(wrap_angle_rad(kPi - a));
  }
  std::sort(crit.begin(), crit.end());
  crit.erase(std::unique(crit.begin(), crit.end(),
                         [](double x, double y) { return std::abs(x - y) < 1e-12; }),
             crit.end());

  std::vector<double> roots;
  std::vector<bool> doubles;
  constexpr double kTangentTol = 1e-14;
  const std::size_t n = crit.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double lo = crit[i];
    const double hi = (i + 1 < n) ? crit[i + 1] : crit[0] + 2.0 * kPi;
    const double glo = g(lo);
    const double ghi = g(hi);
    if (std::abs(glo) <= kTangentTol) {  // root at an extremum: fold / double root
      roots.push_back(wrap_angle_rad(lo));
      doubles.push_back(true);
      continue;
    }
    if (std::abs(ghi) <= kTangentTol) continue;  // handled as the next interval's start
    if ((glo < 0.0) == (ghi < 0.0)) continue;    // g monotonic here: no root
    boost::uintmax_t iters = 200;
    const auto bracket = boost::math::tools::toms748_solve(
        g, lo, hi, glo, ghi, boost::math::tools::eps_tolerance<double>(52), iters);
    roots.push_back(wrap_angle_rad(0.5 * (bracket.first + bracket.second)));
    doubles.push_back(false);
  }

  for (double& r : roots) {
    if (r < -kPi + 1e-12) r = kPi;  // -pi is outside (-pi, pi]: the root is at +pi
  }
  std::vector<Equilibrium> out;
  out.reserve(roots.size());
  for (std::size_t i = 0; i < roots.size(); ++i) {
    const Linearization lin = linearize(ph, roots[i], res);
    Equilibrium e{roots[i], lin.stability == Stability::Stable, lin.eigenvalues};
    e.stability = lin.stability;
    e.double_root = doubles[i];
    out.push_back(e);
  }
  std::sort(out.begin(), out.end(),
            [](const Equilibrium& a, const Equilibrium& b) { return a.theta_rad < b.theta_rad; });
  return out;
}

ResistanceResult equilibrium_resistance(const Physics& ph, double theta_rad) {
  char buf[200];
  ResistanceResult out{false, std::numeric_limits<double>::quiet_NaN(), {}, false};
  if (!std::isfinite(theta_rad)) {
    out.reason = "theta is not a finite number";
    return out;
  }
  const double th = wrap_angle_rad(theta_rad);
  const double quarter = kPi / 2.0;
  const double nearest = std::round(th / quarter) * quarter;
  if (std::abs(th - nearest) < 1e-6) {
    std::snprintf(buf, sizeof buf,
                  "no finite resistance makes %.6g deg an equilibrium (at or near 0, +-90 or 180 deg)",
                  rad_to_deg(th));
    out.reason = buf;
    return out;
  }
  const double l2r = ph.params().tether.length_m / (2.0 * ph.params().orbit.radius_m);
  const double s = std::sin(th);
  const double c = std::cos(th);
  const double res = -ph.derived().critical_res_ohm * ph.ed_rest_scale() * (c + l2r) / (s * c);
  out.res_u_ohm = res - ph.derived().res_i_ohm;
  if (!(res > 0.0)) {
    std::snprintf(buf, sizeof buf,
                  "%.6g deg would need a negative total resistance (%.6g Ohm): not an equilibrium "
                  "for any passive resistor",
                  rad_to_deg(th), res);
    out.reason = buf;
    return out;
  }
  out.stable = linearize(ph, th, res).stability == Stability::Stable;
  if (out.res_u_ohm < 0.0) {
    std::snprintf(buf, sizeof buf,
                  "%.6g deg would need Res_u = %.6g Ohm < 0 (total %.6g Ohm below Res_i = %.6g Ohm)",
                  rad_to_deg(th), out.res_u_ohm, res, ph.derived().res_i_ohm);
    out.reason = buf;
    return out;
  }
  if (out.res_u_ohm > ph.params().actuator.res_u_max_ohm) {
    std::snprintf(buf, sizeof buf,
                  "%.6g deg needs Res_u = %.6g Ohm, above the actuator maximum %.6g Ohm",
                  rad_to_deg(th), out.res_u_ohm, ph.params().actuator.res_u_max_ohm);
    out.reason = buf;
    return out;
  }
  out.feasible = true;
  return out;
}

Eq12Approx eq12_approx(const Physics& ph, double res_u_ohm) {
  const double res = res_total_checked(ph, res_u_ohm);
  const double crit = ph.derived().critical_res_ohm * ph.ed_rest_scale();
  const double l2r = ph.params().tether.length_m / (2.0 * ph.params().orbit.radius_m);
  Eq12Approx a{};
  a.res_total_ohm = res;
  a.critical_res_ohm = crit;
  a.above_critical = res > crit;
  const double ac = std::acos(-l2r);
  a.cos_branch_rad = {-ac, ac};
  if (a.above_critical) {
    const double as = std::asin(crit / res);
    a.sin_branch_rad = {-kPi + as, -as};
  } else {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    a.sin_branch_rad = {nan, nan};
  }
  return a;
}

}  // namespace tether
