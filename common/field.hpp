// Truth-plant effect 3: the Earth's field as a tilted (and optionally offset) dipole that turns
// with the Earth beneath the orbit, instead of the paper's non-tilted centred dipole whose axis
// is the orbit normal.
//
// Geometry (inertial frame, right-handed): z = the Earth's spin axis = the orbit normal (the
// orbit is prograde in the Earth's equatorial plane, z = 0); x = the satellite's direction at
// t = 0 (the perigee on an ellipse, theta1 = 0); the satellite is at R = r (cos theta1,
// sin theta1, 0). The Earth turns about z at omega_E (field.earth_rotation_rad_s); the Greenwich
// meridian is at inertial longitude g(t) = g0 + omega_E t (g0 = field.greenwich_angle_deg).
// The north geomagnetic pole (where the dipole axis pierces the northern hemisphere) has
// colatitude delta (field.dipole_tilt_deg) and Earth-fixed east longitude phi
// (field.dipole_longitude_deg), so at time t its inertial longitude is lambda(t) = g(t) + phi and
//     u_N(t) = (sin delta cos lambda, sin delta sin lambda, cos delta),   m = -M u_N
// (the moment points south: at the equator the field points north, +z, as the paper's B > 0).
// The dipole's centre sits at d(t), the Earth-fixed offset (field.dipole_offset_{x,y,z}_m: x to
// Greenwich, y to 90 deg E, z north) turned by g(t). The field at a point R:
//     rho = R - d,  B(R) = (mu0/4pi) / |rho|^3 [ 3 (m . rho^) rho^ - m ]            (point dipole)
//
// What the rigid in-plane tether uses. For a tether in the orbit plane (direction b, b . z = 0)
// moving in the plane (velocity v, also relative to the corotating plasma of effect 2), the emf
// (v x B) . b = B . (b x v) and the in-plane torque about the pin (I L^2/2) z . [b x (b x B)]
// = -(I L^2/2) B_n see only B_n = B . z: Eqs. 2-5 hold with B replaced by B_n(t) = normal_T(t,
// theta1, r). For the centred dipole (d = 0) rho^ . z = 0 in the plane and
//     B_n = (mu0/4pi) M cos(delta) / r^3       exactly, at every point of the orbit and any time,
// so the tilt scales the paper's B by cos(delta) (0.9871 for IGRF-14 2025) and Eq. 2-10's ED
// terms by cos^2(delta) = 0.9743. With an in-plane offset (d_z = 0) still rho^ . z = 0 and
//     B_n = (mu0/4pi) M cos(delta) / |R - d(t)|^3,
// between cos(delta) (r/(r+|d|))^3 and cos(delta) (r/(r-|d|))^3 of the paper's B; it varies
// around the orbit and over the day at the synodic rate theta1dot - omega_E. An out-of-plane
// offset d_z adds the 3 (m . rho^)(rho^ . z) term.
//
// Neglected: the out-of-plane torque. The in-plane components B_in of the field make the torque
// (I L^2/2) [b (b . B_in) - B_in], i.e. (I L^2/2) (B_in . b_perp) about the in-plane axis
// b_perp = z x b: it tilts the tether out of the orbit plane, which the rigid in-plane model
// (one angle theta2) cannot express. For the centred dipole |B_in| = (mu0/4pi) M sin(delta)
// sqrt(1 + 3 cos^2(theta1 - lambda)) / r^3, so that torque is up to 2 tan(delta) = 0.32 of the
// in-plane ED torque (IGRF-14 2025), oscillating at the synodic rate: it would drive an
// out-of-plane libration that this plant does not integrate. The field is also taken at the
// satellite (the pin), constant along L (as in the paper; L/r = 6.5e-4).
//
// Sources. Dipole terms of IGRF-14 (Alken et al., "International Geomagnetic Reference Field:
// the fourteenth generation", Earth Planets Space, 2025; NOAA NCEI / IAGA V-MOD igrf14coeffs.txt),
// main field at epoch 2025.0, Schmidt semi-normalized, nT: g10 = -29350.0, g11 = -1410.3,
// h11 = 4545.5; quadrupole g20 = -2556.2, g21 = 2950.9, h21 = -3133.6, g22 = 1648.7,
// h22 = -814.2. Centred dipole (e.g. Fraser-Smith, "Centered and eccentric geomagnetic dipoles
// and their poles, 1600-1985", Rev. Geophys. 25(1), 1987): B0 = sqrt(g10^2 + g11^2 + h11^2),
// tilt delta = acos(-g10 / B0) = 9.2106 deg, north geomagnetic pole longitude
// phi = atan2(-h11, -g11) = -72.763 deg (80.79 N, 72.76 W), M = 4 pi a^3 B0 / mu0 = 7.690e22 A m^2
// (a = 6371.2 km; the paper's M = 7.788e22 stays the default of field.dipole_moment_A_m2).
// Eccentric dipole (Fraser-Smith 1987 eqs. for the offset from the quadrupole terms; Koochak &
// Fraser-Smith, "An update on the centered and eccentric geomagnetic dipoles and their poles
// for the years 1980-2015", Earth Space Sci. 4, 2017):
//     L0 = 2 g10 g20 + sqrt3 (g11 g21 + h11 h21),  L1 = -g11 g20 + sqrt3 (g10 g21 + g11 g22 + h11 h22),
//     L2 = -h11 g20 + sqrt3 (g10 h21 - h11 g22 + g11 h22),  E = (L0 g10 + L1 g11 + L2 h11) / (4 B0^2),
//     d = a / (3 B0^2) (L1 - g11 E, L2 - h11 E, L0 - g10 E)
// gives for IGRF-14 2025 d = (-396.5, 391.9, 233.8) km, |d| = 604.6 km toward 22.75 N, 135.33 E
// (igrf14_eccentric_offset_m()). The offset parameters default to 0 (centred dipole): the
// offset is opt-in; `tether-sim ladder` has a rung with it.
//
// Contracts: pure functions; TiltedDipole is immutable and cheap to copy. Angles in radians
// inside, degrees only in the parameters.
#pragma once

#include <array>

#include "common/params.hpp"

namespace tether {

using Vec3 = std::array<double, 3>;

// Schmidt semi-normalized Gauss coefficients of degrees 1 and 2, nT.
struct GaussDipoleQuadrupole {
  double g10, g11, h11;
  double g20, g21, h21, g22, h22;
};
// IGRF-14, epoch 2025.0 (values above).
constexpr GaussDipoleQuadrupole kIgrf14Epoch2025{-29350.0, -1410.3, 4545.5, -2556.2,
                                                 2950.9,   -3133.6, 1648.7, -814.2};
constexpr double kIgrfReferenceRadius_m = 6371.2e3;

// Centred dipole of the coefficients: tilt (colatitude of the north geomagnetic pole) and the
// pole's east longitude, degrees; moment M = 4 pi a^3 B0 / mu0, A m^2.
double dipole_tilt_deg(const GaussDipoleQuadrupole& c);
double dipole_pole_longitude_deg(const GaussDipoleQuadrupole& c);
double dipole_moment_A_m2(const GaussDipoleQuadrupole& c, double mu0_over_4pi_T_m_A);
// Fraser-Smith's eccentric-dipole offset, Earth-fixed (x Greenwich, y 90 E, z north), m.
Vec3 eccentric_offset_m(const GaussDipoleQuadrupole& c);
Vec3 igrf14_eccentric_offset_m();

// B = (mu0/4pi) / |rho|^3 [3 (m . rho^) rho^ - m] of a point dipole m at the origin, at rho.
Vec3 point_dipole_field_T(const Vec3& m_A_m2, const Vec3& rho_m, double mu0_over_4pi_T_m_A);

class TiltedDipole {
 public:
  explicit TiltedDipole(const FieldParams& f);

  // The dipole moment vector m(t) and the dipole's centre d(t), inertial frame.
  Vec3 moment_A_m2(double t_s) const;
  Vec3 centre_m(double t_s) const;
  // The field vector at the inertial point R, T.
  Vec3 field_T(double t_s, const Vec3& r_m) const;
  // B . z at the orbit point (r cos theta1, r sin theta1, 0): what Eqs. 2-5 use.
  double normal_T(double t_s, double theta1_rad, double r_m) const;
  // Whether B_n depends on time and position other than through 1/r^3 (an offset).
  bool offset() const { return offset_; }
  // cos(delta): B_n / (mu0/4pi M / r^3) of the centred dipole.
  double cos_tilt() const { return cos_tilt_; }

 private:
  double k_;  // mu0/4pi
  double moment_;
  double sin_tilt_, cos_tilt_;
  double pole_lon0_rad_;  // g0 + phi
  double greenwich0_rad_;
  double omega_e_;
  Vec3 offset_ecef_m_;
  bool offset_;
};

}  // namespace tether
