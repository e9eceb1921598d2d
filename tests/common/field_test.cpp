// Truth-plant effect 3 (common/field.hpp): the tilted, offset dipole turning with the Earth.
// Checks: the IGRF-14 defaults follow from the Gauss coefficients; the field against the
// gradient of the dipole's scalar potential and against the vector formula written here with
// the pole placed from its geographic coordinates; B_n around the orbit and over the day against
// cos(tilt) (centred) and cos(tilt) (r/|R - d|)^3 (offset in the plane); the eccentric-dipole
// offset against the first-order shift of an axial dipole; the switch inert when off and at
// tilt 0; the Physics with a centred tilted dipole equals the paper's with B cos(tilt).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "common/equilibria.hpp"
#include "common/field.hpp"
#include "common/physics.hpp"

namespace tether {
namespace {

double dot3(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm3(const Vec3& a) { return std::sqrt(dot3(a, a)); }

// Scalar potential of a point dipole, B = -grad V: V = (mu0/4pi) m . rho / |rho|^3.
double potential(const Vec3& m, const Vec3& rho) {
  const double r = norm3(rho);
  return 1e-7 * dot3(m, rho) / (r * r * r);
}

Params tilted(double tilt_deg = FieldParams{}.dipole_tilt_deg) {
  Params p;
  p.field.tilted_dipole = 1;
  p.field.dipole_tilt_deg = tilt_deg;
  return p;
}

void expect_field_bit_identical(const Physics& a, const Physics& b) {
  for (double th = -3.1; th < 3.2; th += 0.37) {
    for (double rate : {-1e-3, 0.0, 2e-4}) {
      const TetherState x{th, rate};
      for (const ResistorInput& u : {ResistorInput{false, 545.8}, ResistorInput{true, 0.0}}) {
        for (double t : {0.0, 1234.5, 86400.0}) {
          EXPECT_EQ(a.derivatives(t, x, u).rate_rad_s, b.derivatives(t, x, u).rate_rad_s);
          EXPECT_EQ(a.electrical(t, x, u).emf_V, b.electrical(t, x, u).emf_V);
          EXPECT_EQ(a.force_N(t, x, u), b.force_N(t, x, u));
          EXPECT_EQ(a.orbit(t).field_T, b.orbit(t).field_T);
          const TetherState ya = rk4_step(a, t, x, u, 1.0);
          const TetherState yb = rk4_step(b, t, x, u, 1.0);
          EXPECT_EQ(ya.theta_rad, yb.theta_rad);
          EXPECT_EQ(ya.rate_rad_s, yb.rate_rad_s);
        }
      }
    }
  }
  EXPECT_EQ(a.ed_rest_scale(), b.ed_rest_scale());
  EXPECT_EQ(a.ed_rate_scale(), b.ed_rate_scale());
}

TEST(Field, DefaultsAreIgrf14CentredDipoleAtEpoch2025) {
  const FieldParams f;
  EXPECT_NEAR(f.dipole_tilt_deg, dipole_tilt_deg(kIgrf14Epoch2025), 1e-12);
  EXPECT_NEAR(f.dipole_longitude_deg, dipole_pole_longitude_deg(kIgrf14Epoch2025), 1e-12);
  // tan(tilt) = sqrt(g11^2 + h11^2) / |g10|, written out: 4759.3 / 29350.
  const double tan_tilt = std::hypot(1410.3, 4545.5) / 29350.0;
  EXPECT_NEAR(std::tan(f.dipole_tilt_deg * std::numbers::pi / 180.0), tan_tilt, 1e-12);
  EXPECT_GT(f.dipole_tilt_deg, 9.0);
  EXPECT_LT(f.dipole_tilt_deg, 9.5);
  // The pole is in the western hemisphere (Canadian Arctic), g11 < 0 and h11 > 0.
  EXPECT_LT(f.dipole_longitude_deg, -60.0);
  EXPECT_GT(f.dipole_longitude_deg, -80.0);
  // M = 4 pi a^3 B0 / mu0 within 1.5 % of the paper's IGRF-2000 value (the moment decays).
  const double m = dipole_moment_A_m2(kIgrf14Epoch2025, 1e-7);
  EXPECT_LT(m, f.dipole_moment_A_m2);
  EXPECT_GT(m, 0.985 * f.dipole_moment_A_m2);
  EXPECT_EQ(f.tilted_dipole, 0u);
  EXPECT_EQ(f.dipole_offset_x_m, 0.0);
  EXPECT_EQ(f.dipole_offset_y_m, 0.0);
  EXPECT_EQ(f.dipole_offset_z_m, 0.0);
}

TEST(Field, PointDipoleIsMinusTheGradientOfItsPotential) {
  const Vec3 m{1.2e22, -3.4e22, -7.0e22};
  for (const Vec3& rho : {Vec3{7.0e6, 1.0e6, -2.0e6}, Vec3{-3.0e6, 6.5e6, 0.5e6},
                          Vec3{1.0e5, -2.0e5, 7.6e6}}) {
    const Vec3 b = point_dipole_field_T(m, rho, 1e-7);
    for (int i = 0; i < 3; ++i) {
      const double h = 10.0;  // m; central difference, error ~ h^2 / r^2 ~ 2e-12
      Vec3 a = rho, c = rho;
      a[i] += h;
      c[i] -= h;
      const double grad = (potential(m, a) - potential(m, c)) / (2.0 * h);
      EXPECT_NEAR(b[i], -grad, 1e-7 * norm3(b)) << i;
    }
  }
}

TEST(Field, EquatorialFieldOfTheUntiltedDipolePointsNorthWithThePapersMagnitude) {
  const TiltedDipole dip(tilted(0.0).field);
  const Derived d = derive(Params{});
  for (double th1 : {0.0, 1.0, -2.5}) {
    const double r = 7671.0e3;
    const Vec3 b = dip.field_T(5000.0, Vec3{r * std::cos(th1), r * std::sin(th1), 0.0});
    EXPECT_NEAR(b[0], 0.0, 1e-20);
    EXPECT_NEAR(b[1], 0.0, 1e-20);
    EXPECT_NEAR(b[2], d.field_T, 1e-15 * d.field_T);
  }
}

// The pole from its geographic coordinates: latitude 90 - tilt, east longitude phi, turned by
// the Greenwich angle g0 + omega_E t; the moment points away from it. Then the direct formula
// B = mu0/(4 pi r^3) [3 (m . r^) r^ - m].
TEST(Field, TiltedDipoleFieldMatchesTheDirectVectorFormula) {
  Params p = tilted();
  p.field.greenwich_angle_deg = 33.0;
  p.field.dipole_offset_x_m = -396.5e3;
  p.field.dipole_offset_y_m = 391.9e3;
  p.field.dipole_offset_z_m = 233.8e3;
  const TiltedDipole dip(p.field);
  const double lat = (90.0 - p.field.dipole_tilt_deg) * std::numbers::pi / 180.0;
  for (double t : {0.0, 3600.0, 43082.0, 86164.0 * 3.3}) {
    const double g = 33.0 * std::numbers::pi / 180.0 + 7.2921150e-5 * t;
    const double lon = g + p.field.dipole_longitude_deg * std::numbers::pi / 180.0;
    const Vec3 pole{std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat)};
    const Vec3 m{-7.788e22 * pole[0], -7.788e22 * pole[1], -7.788e22 * pole[2]};
    const Vec3 d{std::cos(g) * -396.5e3 - std::sin(g) * 391.9e3,
                 std::sin(g) * -396.5e3 + std::cos(g) * 391.9e3, 233.8e3};
    for (double th1 = -3.0; th1 < 3.2; th1 += 0.7) {
      const Vec3 R{7671.0e3 * std::cos(th1), 7671.0e3 * std::sin(th1), 0.0};
      const Vec3 rho{R[0] - d[0], R[1] - d[1], R[2] - d[2]};
      const double r = norm3(rho);
      const Vec3 rh{rho[0] / r, rho[1] / r, rho[2] / r};
      const double mr = dot3(m, rh);
      const double k = 1e-7 / (r * r * r);
      const Vec3 want{k * (3 * mr * rh[0] - m[0]), k * (3 * mr * rh[1] - m[1]),
                      k * (3 * mr * rh[2] - m[2])};
      const Vec3 got = dip.field_T(t, R);
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(got[i], want[i], 1e-12 * norm3(want));
      EXPECT_NEAR(dip.normal_T(t, th1, 7671.0e3), want[2], 1e-12 * norm3(want));
    }
  }
}

// Centred: B_n = B cos(tilt) at every point of the orbit at every time (the tilt's modulation
// of the normal component is a constant factor); the in-plane part reaches B sin(tilt) .. 2 B
// sin(tilt), the size of the neglected out-of-plane torque.
TEST(Field, CentredTiltedDipoleNormalComponentIsCosTiltEverywhereAndAlways) {
  for (double tilt : {9.2106, 30.0, 80.0}) {
    const TiltedDipole dip(tilted(tilt).field);
    const double b0 = derive(Params{}).field_T;
    const double r = 7671.0e3;
    double lo = 1e9, hi = -1e9, in_lo = 1e9, in_hi = -1e9, sum = 0.0;
    int n = 0;
    for (double t = 0.0; t < 86164.0; t += 1111.1) {
      for (double th1 = -std::numbers::pi; th1 < std::numbers::pi; th1 += 0.05) {
        const Vec3 b = dip.field_T(t, Vec3{r * std::cos(th1), r * std::sin(th1), 0.0});
        lo = std::min(lo, b[2]);
        hi = std::max(hi, b[2]);
        sum += b[2];
        ++n;
        const double in = std::hypot(b[0], b[1]);
        in_lo = std::min(in_lo, in);
        in_hi = std::max(in_hi, in);
      }
    }
    const double c = std::cos(tilt * std::numbers::pi / 180.0);
    const double s = std::sin(tilt * std::numbers::pi / 180.0);
    EXPECT_NEAR(lo, b0 * c, 1e-12 * b0);
    EXPECT_NEAR(hi, b0 * c, 1e-12 * b0);
    EXPECT_NEAR(sum / n, b0 * c, 1e-12 * b0);
    EXPECT_NEAR(in_lo, b0 * s, 2e-3 * b0 * s);
    EXPECT_NEAR(in_hi, 2.0 * b0 * s, 2e-3 * b0 * s);
  }
}

// An offset in the orbit plane: B_n = B cos(tilt) (r/|R - d|)^3, extremes at |R - d| = r -+ |d|;
// periodic over the day at a fixed inertial point, and at the synodic period 2 pi/(w - w_E) for
// the satellite on its circular orbit.
TEST(Field, InPlaneOffsetModulatesTheNormalComponentAroundTheOrbitAndOverTheDay) {
  Params p = tilted();
  p.field.dipole_offset_x_m = 300.0e3;
  p.field.dipole_offset_y_m = -400.0e3;  // |d| = 500 km
  const TiltedDipole dip(p.field);
  const double r = 7671.0e3, dm = 500.0e3;
  const double bc = derive(Params{}).field_T * std::cos(p.field.dipole_tilt_deg * std::numbers::pi / 180.0);
  double lo = 1e9, hi = -1e9;
  for (double th1 = -std::numbers::pi; th1 < std::numbers::pi; th1 += 1e-4) {
    const double bn = dip.normal_T(1000.0, th1, r);
    lo = std::min(lo, bn);
    hi = std::max(hi, bn);
  }
  EXPECT_NEAR(hi, bc * std::pow(r / (r - dm), 3), 1e-6 * bc);
  EXPECT_NEAR(lo, bc * std::pow(r / (r + dm), 3), 1e-6 * bc);
  const double day = 2.0 * std::numbers::pi / 7.2921150e-5;
  EXPECT_NEAR(dip.normal_T(500.0, 0.3, r), dip.normal_T(500.0 + day, 0.3, r), 1e-9 * bc);
  EXPECT_GT(std::abs(dip.normal_T(500.0, 0.3, r) - dip.normal_T(500.0 + day / 3, 0.3, r)),
            0.05 * bc);

  const Physics ph(p);
  const double w = derive(p).omega_rad_s;
  const double syn = 2.0 * std::numbers::pi / (w - 7.2921150e-5);
  for (double t : {0.0, 2000.0, 5000.0}) {
    EXPECT_NEAR(ph.orbit(t).field_T, ph.orbit(t + syn).field_T, 1e-9 * bc);
    EXPECT_NEAR(ph.orbit(t).field_T, dip.normal_T(t, w * t, r), 1e-15 * bc);
  }
  // The Physics uses B_n(t) in the emf: Eq. 2 with the direct formula's B_n.
  const TetherState x{deg_to_rad(-30.0), 1e-4};
  const double L = 5000.0;
  for (double t : {100.0, 4321.0}) {
    const double th1 = w * t;
    const Vec3 b = dip.field_T(t, Vec3{r * std::cos(th1), r * std::sin(th1), 0.0});
    const double want =
        b[2] * L * (r * w * std::cos(x.theta_rad) + 0.5 * L * (w + x.rate_rad_s));
    EXPECT_NEAR(ph.electrical(t, x, ResistorInput{false, 545.8}).emf_V, want, 1e-12 * want);
  }
}

// First-order shift of an axial dipole g10 by d: along z it adds g20 = 2 g10 d / a, along x
// g21 = sqrt(3) g10 d / a (from -d dV/dz and -d dV/dx of V = g10 a^3 cos(theta) / r^2 with the
// Schmidt P20 = (3 cos^2 - 1)/2, P21 = sqrt(3) sin cos). Fraser-Smith's formulas must invert it.
TEST(Field, EccentricOffsetInvertsTheShiftOfAnAxialDipole) {
  const double a = kIgrfReferenceRadius_m, g10 = -30000.0, d = 400.0e3;
  const Vec3 z = eccentric_offset_m({g10, 0, 0, 2.0 * g10 * d / a, 0, 0, 0, 0});
  EXPECT_NEAR(z[0], 0.0, 1e-6);
  EXPECT_NEAR(z[1], 0.0, 1e-6);
  EXPECT_NEAR(z[2], d, 1e-6 * d);
  const Vec3 x = eccentric_offset_m({g10, 0, 0, 0, std::sqrt(3.0) * g10 * d / a, 0, 0, 0});
  EXPECT_NEAR(x[0], d, 1e-6 * d);
  EXPECT_NEAR(x[1], 0.0, 1e-6);
  EXPECT_NEAR(x[2], 0.0, 1e-6);
  const Vec3 y = eccentric_offset_m({g10, 0, 0, 0, 0, std::sqrt(3.0) * g10 * d / a, 0, 0});
  EXPECT_NEAR(y[1], d, 1e-6 * d);
  // IGRF-14 2025: a few hundred km (the eccentric dipole is well known to sit 500-600 km off
  // the centre, toward the western Pacific: northern hemisphere, eastern longitudes).
  const Vec3 e = igrf14_eccentric_offset_m();
  EXPECT_GT(norm3(e), 500.0e3);
  EXPECT_LT(norm3(e), 700.0e3);
  EXPECT_GT(e[2], 0.0);
  EXPECT_GT(std::atan2(e[1], e[0]), std::numbers::pi / 2);
}

TEST(Field, SwitchOffIsThePapersPhysicsBitForBit) {
  Params p;
  p.field.dipole_tilt_deg = 45.0;
  p.field.dipole_offset_x_m = 600.0e3;
  p.field.greenwich_angle_deg = 10.0;
  expect_field_bit_identical(Physics(p), Physics(Params{}));
  EXPECT_TRUE(truth_effects(p).empty());
  Params e = p;
  e.orbit.eccentricity = 0.02;
  Params e0;
  e0.orbit.eccentricity = 0.02;
  expect_field_bit_identical(Physics(e), Physics(e0));
}

TEST(Field, TiltZeroWithoutOffsetIsThePapersPhysicsBitForBit) {
  const Params p = tilted(0.0);
  ASSERT_EQ(truth_effects(p), std::vector<std::string>{"tilted_dipole"});
  expect_field_bit_identical(Physics(p), Physics(Params{}));
  Params e = tilted(0.0);
  e.orbit.eccentricity = 0.03;
  Params e0;
  e0.orbit.eccentricity = 0.03;
  expect_field_bit_identical(Physics(e), Physics(e0));
}

TEST(Field, ModelPhysicsNeverHasTheTilt) {
  Params p = tilted();
  p.field.dipole_offset_y_m = 1e5;
  expect_field_bit_identical(model_physics(p), Physics(Params{}));
}

// The centred tilted dipole is the paper's physics with the dipole moment M cos(tilt): the same
// derivatives (to rounding), and Eq. 11 holds the target at cos^2(tilt) (Res_u* + Res_i) - Res_i.
TEST(Field, CentredTiltIsThePapersPhysicsWithTheMomentScaledByCosTilt) {
  for (double ecc : {0.0, 0.02}) {
    Params p = tilted();
    p.orbit.eccentricity = ecc;
    Params q;
    q.orbit.eccentricity = ecc;
    const double c = std::cos(p.field.dipole_tilt_deg * std::numbers::pi / 180.0);
    q.field.dipole_moment_A_m2 *= c;
    const Physics a(p), b(q);
    for (double th = -3.0; th < 3.1; th += 0.5) {
      const TetherState x{th, 3e-4};
      for (double t : {0.0, 777.7, 40000.0}) {
        const ResistorInput u{false, 300.0};
        const TetherState da = a.derivatives(t, x, u), db = b.derivatives(t, x, u);
        EXPECT_NEAR(da.rate_rad_s, db.rate_rad_s, 1e-13 * std::abs(db.rate_rad_s) + 1e-22);
        const TetherState ya = rk4_step(a, t, x, u, 1.0), yb = rk4_step(b, t, x, u, 1.0);
        EXPECT_NEAR(ya.theta_rad, yb.theta_rad, 1e-14);
        EXPECT_NEAR(ya.rate_rad_s, yb.rate_rad_s, 1e-18);
      }
    }
  }
  const Physics truth(tilted());
  const Physics paper{Params{}};
  const double c = std::cos(FieldParams{}.dipole_tilt_deg * std::numbers::pi / 180.0);
  const double res_i = paper.derived().res_i_ohm;
  for (double deg : {-14.08, -100.0, -165.93}) {
    const ResistanceResult want = equilibrium_resistance(paper, deg_to_rad(deg));
    const ResistanceResult got = equilibrium_resistance(truth, deg_to_rad(deg));
    ASSERT_TRUE(want.feasible && got.feasible);
    EXPECT_NEAR(got.res_u_ohm, c * c * (want.res_u_ohm + res_i) - res_i, 1e-9 * want.res_u_ohm);
    // ... and that resistance holds the target at rest in the full right-hand side.
    const TetherState d =
        truth.derivatives(0.0, TetherState{deg_to_rad(deg), 0.0}, ResistorInput{false, got.res_u_ohm});
    EXPECT_NEAR(d.rate_rad_s, 0.0, 1e-18);
  }
}

}  // namespace
}  // namespace tether
