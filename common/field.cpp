#include "common/field.hpp"

#include <cmath>
#include <numbers>

namespace tether {

namespace {
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double b0_nT(const GaussDipoleQuadrupole& c) {
  return std::sqrt(c.g10 * c.g10 + c.g11 * c.g11 + c.h11 * c.h11);
}
}  // namespace

double dipole_tilt_deg(const GaussDipoleQuadrupole& c) {
  return std::acos(-c.g10 / b0_nT(c)) * 180.0 / std::numbers::pi;
}

double dipole_pole_longitude_deg(const GaussDipoleQuadrupole& c) {
  return std::atan2(-c.h11, -c.g11) * 180.0 / std::numbers::pi;
}

double dipole_moment_A_m2(const GaussDipoleQuadrupole& c, double mu0_over_4pi_T_m_A) {
  const double a = kIgrfReferenceRadius_m;
  return a * a * a * b0_nT(c) * 1e-9 / mu0_over_4pi_T_m_A;
}

Vec3 eccentric_offset_m(const GaussDipoleQuadrupole& c) {
  const double s3 = std::sqrt(3.0);
  const double b2 = c.g10 * c.g10 + c.g11 * c.g11 + c.h11 * c.h11;
  const double l0 = 2.0 * c.g10 * c.g20 + s3 * (c.g11 * c.g21 + c.h11 * c.h21);
  const double l1 = -c.g11 * c.g20 + s3 * (c.g10 * c.g21 + c.g11 * c.g22 + c.h11 * c.h22);
  const double l2 = -c.h11 * c.g20 + s3 * (c.g10 * c.h21 - c.h11 * c.g22 + c.g11 * c.h22);
  const double e = (l0 * c.g10 + l1 * c.g11 + l2 * c.h11) / (4.0 * b2);
  const double k = kIgrfReferenceRadius_m / (3.0 * b2);
  return Vec3{k * (l1 - c.g11 * e), k * (l2 - c.h11 * e), k * (l0 - c.g10 * e)};
}

Vec3 igrf14_eccentric_offset_m() { return eccentric_offset_m(kIgrf14Epoch2025); }

Vec3 point_dipole_field_T(const Vec3& m, const Vec3& rho, double mu0_over_4pi_T_m_A) {
  const double r2 = dot(rho, rho);
  const double r = std::sqrt(r2);
  const double k = mu0_over_4pi_T_m_A / (r2 * r);
  const double mr = dot(m, rho) / r2;  // (m . rho^) / |rho|
  return Vec3{k * (3.0 * mr * rho[0] - m[0]), k * (3.0 * mr * rho[1] - m[1]),
              k * (3.0 * mr * rho[2] - m[2])};
}

TiltedDipole::TiltedDipole(const FieldParams& f)
    : k_(f.mu0_over_4pi_T_m_A),
      moment_(f.dipole_moment_A_m2),
      sin_tilt_(std::sin(f.dipole_tilt_deg * std::numbers::pi / 180.0)),
      cos_tilt_(std::cos(f.dipole_tilt_deg * std::numbers::pi / 180.0)),
      pole_lon0_rad_((f.greenwich_angle_deg + f.dipole_longitude_deg) * std::numbers::pi / 180.0),
      greenwich0_rad_(f.greenwich_angle_deg * std::numbers::pi / 180.0),
      omega_e_(f.earth_rotation_rad_s),
      offset_ecef_m_{f.dipole_offset_x_m, f.dipole_offset_y_m, f.dipole_offset_z_m},
      offset_(f.dipole_offset_x_m != 0.0 || f.dipole_offset_y_m != 0.0 ||
              f.dipole_offset_z_m != 0.0) {}

Vec3 TiltedDipole::moment_A_m2(double t_s) const {
  const double lam = pole_lon0_rad_ + omega_e_ * t_s;
  return Vec3{-moment_ * sin_tilt_ * std::cos(lam), -moment_ * sin_tilt_ * std::sin(lam),
              -moment_ * cos_tilt_};
}

Vec3 TiltedDipole::centre_m(double t_s) const {
  const double g = greenwich0_rad_ + omega_e_ * t_s;
  const double c = std::cos(g);
  const double s = std::sin(g);
  return Vec3{c * offset_ecef_m_[0] - s * offset_ecef_m_[1],
              s * offset_ecef_m_[0] + c * offset_ecef_m_[1], offset_ecef_m_[2]};
}

Vec3 TiltedDipole::field_T(double t_s, const Vec3& r_m) const {
  const Vec3 d = centre_m(t_s);
  return point_dipole_field_T(moment_A_m2(t_s), Vec3{r_m[0] - d[0], r_m[1] - d[1], r_m[2] - d[2]},
                              k_);
}

double TiltedDipole::normal_T(double t_s, double theta1_rad, double r_m) const {
  if (!offset_) return k_ * moment_ / (r_m * r_m * r_m) * cos_tilt_;
  return field_T(t_s, Vec3{r_m * std::cos(theta1_rad), r_m * std::sin(theta1_rad), 0.0})[2];
}

}  // namespace tether
