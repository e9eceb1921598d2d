// Relative equilibria of the tether on a circular orbit (paper Sec. III).
//
// Eq. 11:  -m_c L^2 w^2 sin(th) cos(th) - (B^2 L^3 / 2 Res) [ r w cos(th) + (L/2) w ] = 0,
// equivalently (divide by -m_c L^2 w^2)
//          g(th) = sin(th) cos(th) + c (cos(th) + L/(2r)) = 0,   c = Res_crit / Res,
//          Res_crit = B^2 L r / (2 m_c w)   (143.238 Ohm for the paper's tether),
//          Res = Res_u + Res_i.
// g'(th) = cos(2 th) - c sin(th) vanishes where 2 s^2 + c s - 1 = 0 (s = sin th), so the extrema
// of g are known in closed form; between consecutive extrema g is monotonic and holds at most one
// root, found by a bracketing solver of Brent's class (TOMS 748, boost::math::tools::toms748_solve)
// to full double precision. A root at an extremum (|g| <= 1e-14 there: the fold near
// Res_u ~ 100 Ohm, where two roots merge) is reported once, as a double root. Roots within 1e-12
// of -pi are reported as +pi.
//
// Linearization (Eigen): x = (theta, rate), J = [[0, 1], [a, -k_d]] with
//   a   = -3 w^2 cos(2 th) + (3 B^2 L / (2 m_c Res)) r w sin(th),  k_d = 3 B^2 L^2 / (4 m_c Res),
// eigenvalues from Eigen::EigenSolver (reported). Classification by the analytic criterion on the
// trace tr = -k_d and determinant det = -a (not by the eigenvalues' real parts, which for a
// stable focus scale as 1/Res and fall below any fixed tolerance at large Res): Unstable if
// det < 0 (saddle) or tr > 0; Stable if det > 0 and tr < 0; Marginal if det > 0 and tr = 0 (open
// circuit: undamped centre) or det = 0 to rounding (|det| <= 1e-12 times the magnitude of a's
// two terms: a fold). `stable` == (stability == Stable).
//
// Truth effects (common/physics.hpp): with the corotating plasma or a tip mass the ED terms
// scale (Physics::ed_rest_scale, ed_rate_scale; 1 when off): Res_crit above becomes
// Res_crit * ed_rest_scale, the k r w sin(th) term of a likewise, and k_d becomes
// k_d * ed_rate_scale. Everything here then holds for that truth as written.
//
// Eq. 12 approximations (Res compared with Res_crit):
//   cos(th) ~ -L/(2r)                           (two roots near +-90 deg, any Res)
//   sin(th) ~ -Res_crit / Res, if Res > Res_crit (two more roots in (-180, 0))
#pragma once

#include <array>
#include <complex>
#include <string>
#include <vector>

#include "common/physics.hpp"

namespace tether {

enum class Stability : unsigned char { Stable, Unstable, Marginal };
const char* to_string(Stability s);

struct Equilibrium {
  double theta_rad;  // in (-pi, pi]
  bool stable;       // stability == Stable (trace < 0 < determinant of the Jacobian)
  std::array<std::complex<double>, 2> eigenvalues;  // 1/s
  Stability stability = Stability::Marginal;
  bool double_root = false;  // root at an extremum of g (fold): multiplicity 2
};

// Jacobian of (theta, rate) dynamics of Eq. 10 at (theta, rate = 0) for total resistance res
// (+inf: open circuit), its eigenvalues and classification.
struct Linearization {
  std::array<double, 4> jacobian;  // row-major [[0,1],[a,-k_d]]
  std::array<std::complex<double>, 2> eigenvalues;
  Stability stability;
};
Linearization linearize(const Physics& ph, double theta_rad, double res_total_ohm);

// All roots of Eq. 11 in (-pi, pi], ascending, for control resistance res_u_ohm (>= -Res_i,
// finite, or +inf for open circuit). Uses the circular orbit of radius orbit.radius_m.
// Throws std::invalid_argument if res_u_ohm is NaN or Res_u + Res_i <= 0 (programmer error:
// callers validate input first).
std::vector<Equilibrium> equilibria(const Physics& ph, double res_u_ohm);

// Inverse of Eq. 11: Res = -Res_crit (cos th + L/2r) / (sin th cos th), Res_u = Res - Res_i.
// feasible = false (with a one-line reason) when th is within 1e-6 rad of 0, +-90 deg or 180 deg
// (no finite resistance), when Res_u would be negative, or when Res_u exceeds
// actuator.res_u_max_ohm. res_u_ohm is filled whenever it is finite (also when infeasible).
struct ResistanceResult {
  bool feasible;
  double res_u_ohm;
  std::string reason;  // empty when feasible
  bool stable = false;  // stability of that equilibrium at that resistance (when finite)
};
ResistanceResult equilibrium_resistance(const Physics& ph, double theta_rad);

// Eq. 12's approximate roots beside the exact ones.
struct Eq12Approx {
  double res_total_ohm;
  double critical_res_ohm;  // B^2 L r / (2 m_c w)
  bool above_critical;      // Res > Res_crit: the sin branch exists
  std::array<double, 2> cos_branch_rad;  // +-acos(-L/2r)
  std::array<double, 2> sin_branch_rad;  // -pi + asin(Res_crit/Res), -asin(Res_crit/Res); NaN if none
};
Eq12Approx eq12_approx(const Physics& ph, double res_u_ohm);

}  // namespace tether
