// Truth-plant effect 5 (common/oml.hpp): bare-tether OML current. Checks: the dense-plasma limit
// is Eq. 2's ohmic current with the arm L/2; the thin-plasma short-tether closed forms (Res_u = 0
// and Res_u > 0, the latter's anodic bias from its own scalar equation); the ceiling, the
// monotone growth with density, the arm inside (0, L) on the side the anode sets, odd symmetry
// in the emf; the day/night density.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "common/oml.hpp"
#include "common/physics.hpp"

namespace tether {
namespace {

constexpr double kL = 5000.0;
constexpr double kResI = 43.6085;
const double kPerimeter = 2.0 * std::sqrt(std::numbers::pi * std::numbers::pi * 1e-6);  // 2 pi R, R = 1 mm

TEST(Oml, CollectionConstantIsTheThinCylinderOmlRate) {
  // e n p / pi * sqrt(2 e / m_e) for n = 1e11, p = 2 pi mm, written out.
  const double want = 1.602176634e-19 * 1e11 * (2e-3 * std::numbers::pi) / std::numbers::pi *
                      std::sqrt(2.0 * 1.602176634e-19 / 9.1093837015e-31);
  EXPECT_NEAR(oml_k_A_per_m_sqrtV(1e11, kPerimeter), want, 1e-12 * want);
  EXPECT_NEAR(kPerimeter, 2e-3 * std::numbers::pi, 1e-15);
}

TEST(Oml, DensePlasmaGivesTheOhmicCurrentWithArmHalfTheLength) {
  for (double emf : {621.0, -300.0}) {
    for (double res_u : {0.0, 101.2, 545.8}) {
      const OmlProfile o =
          oml_profile(emf, kL, kResI, res_u, oml_k_A_per_m_sqrtV(1e16, kPerimeter));
      const double ohmic = emf / (res_u + kResI);
      EXPECT_NEAR(o.load_current_A, ohmic, 2e-3 * std::abs(ohmic)) << emf << " " << res_u;
      EXPECT_NEAR(o.moment_A_m2 / (o.integral_A_m * kL), 0.5, 2e-3);
      EXPECT_NEAR(o.power_W, ohmic * ohmic * (res_u + kResI), 5e-3 * ohmic * ohmic * (res_u + kResI));
      EXPECT_LT(o.anodic_length_m, 0.01 * kL);
    }
  }
}

// Negligible wire resistance and no load: Delta = E (L - xi), I_L = (2/3) k sqrt(E) L^1.5, the
// torque arm (centroid of the force, int s I ds / int I ds) 5 L / 14 from the pin with the anode
// at the tip (emf > 0), 9 L / 14 mirrored.
TEST(Oml, ThinPlasmaShortTetherClosedForm) {
  const double k = oml_k_A_per_m_sqrtV(1e10, kPerimeter);
  for (double emf : {621.0, -621.0, 50.0}) {
    const OmlProfile o = oml_profile(emf, kL, 1e-9, 0.0, k);
    const double e = std::abs(emf) / kL;
    const double want = std::copysign(2.0 / 3.0 * k * std::sqrt(e) * std::pow(kL, 1.5), emf);
    EXPECT_NEAR(o.load_current_A, want, 1e-4 * std::abs(want));
    const double arm = o.moment_A_m2 / (o.integral_A_m * kL);
    EXPECT_NEAR(arm, emf > 0 ? 5.0 / 14.0 : 9.0 / 14.0, 1e-5);
    EXPECT_NEAR(o.integral_A_m, 0.6 * o.load_current_A * kL, 1e-5 * std::abs(o.load_current_A) * kL);
    EXPECT_NEAR(o.anodic_length_m, kL, 1e-6 * kL);
  }
}

// With a load, the bias falls linearly from Delta0 and the anodic segment is Delta0 / E long:
// E L - Delta0 = Res_u I,  I = (2/3) k Delta0^1.5 / E (solved here by bisection).
TEST(Oml, ThinPlasmaShortTetherWithLoad) {
  const double k = oml_k_A_per_m_sqrtV(1e10, kPerimeter);
  const double emf = 621.0, e = emf / kL, res_u = 545.8;
  double lo = 0.0, hi = emf;
  for (int i = 0; i < 200; ++i) {
    const double d0 = 0.5 * (lo + hi);
    const double f = d0 - emf + res_u * 2.0 / 3.0 * k * std::pow(d0, 1.5) / e;
    (f > 0 ? hi : lo) = d0;
  }
  const double d0 = 0.5 * (lo + hi);
  const OmlProfile o = oml_profile(emf, kL, 1e-9, res_u, k);
  EXPECT_NEAR(o.anode_bias_V, d0, 1e-4 * d0);
  EXPECT_NEAR(o.load_current_A, 2.0 / 3.0 * k * std::pow(d0, 1.5) / e, 1e-4 * o.load_current_A);
  EXPECT_NEAR(o.anodic_length_m, d0 / e, 2e-3 * kL);
}

TEST(Oml, CurrentHasTheOhmicCeilingGrowsWithDensityAndItsArmStaysInsideTheTether) {
  for (double emf : {621.0, -450.0}) {
    for (double res_u : {0.0, 101.2, 545.8, 5000.0}) {
      double last = 0.0;
      for (double n = 1e8; n < 1e15; n *= 3.0) {
        const OmlProfile o = oml_profile(emf, kL, kResI, res_u, oml_k_A_per_m_sqrtV(n, kPerimeter));
        const double ceiling = std::abs(emf) / (res_u + kResI);
        SCOPED_TRACE(testing::Message() << "emf " << emf << " res_u " << res_u << " n " << n);
        EXPECT_GT(o.load_current_A * emf, 0.0);
        EXPECT_LE(std::abs(o.load_current_A), ceiling * (1.0 + 1e-9));
        EXPECT_GE(std::abs(o.load_current_A), last * (1.0 - 1e-6));
        last = std::abs(o.load_current_A);
        const double arm = o.moment_A_m2 / (o.integral_A_m * kL);
        EXPECT_GT(arm, 0.0);
        EXPECT_LT(arm, 1.0);
        if (emf > 0) EXPECT_LE(arm, 0.5 + 1e-6);
        else EXPECT_GE(arm, 0.5 - 1e-6);
        // The current never exceeds I_L anywhere, so the force integral is at most I_L L.
        EXPECT_LE(std::abs(o.integral_A_m), std::abs(o.load_current_A) * kL * (1.0 + 1e-9));
      }
    }
  }
  const OmlProfile a = oml_profile(400.0, kL, kResI, 300.0, oml_k_A_per_m_sqrtV(1e11, kPerimeter));
  const OmlProfile b = oml_profile(-400.0, kL, kResI, 300.0, oml_k_A_per_m_sqrtV(1e11, kPerimeter));
  EXPECT_EQ(a.load_current_A, -b.load_current_A);
  EXPECT_NEAR(a.moment_A_m2 - b.moment_A_m2, a.integral_A_m * kL, 1e-9 * std::abs(a.moment_A_m2));
  EXPECT_EQ(oml_profile(0.0, kL, kResI, 300.0, 1e-5).load_current_A, 0.0);
}

TEST(Oml, DensityIsDayAtTheSubsolarPointNightOppositeAndTheMeanOnTheTerminator) {
  const double sun = 0.7;
  EXPECT_NEAR(electron_density_m3(sun, sun, 1e11, 1e10, 0.1), 1e11, 1e11 * 1e-8);
  EXPECT_NEAR(electron_density_m3(sun + std::numbers::pi, sun, 1e11, 1e10, 0.1), 1e10, 1e10 * 1e-7);
  EXPECT_NEAR(electron_density_m3(sun + std::numbers::pi / 2, sun, 1e11, 1e10, 0.1), 5.5e10, 1e-3);
}

Params with_oml(double n_day, double n_night) {
  Params p;
  p.field.oml = 1;
  p.field.ne_day_m3 = n_day;
  p.field.ne_night_m3 = n_night;
  return p;
}

TEST(OmlPhysics, SwitchOffIsThePapersPhysicsBitForBit) {
  Params p;
  p.field.ne_day_m3 = 1e8;
  p.field.ne_night_m3 = 1e7;
  p.field.sun_longitude_deg = 40.0;
  const Physics a(p), b{Params{}};
  EXPECT_TRUE(truth_effects(p).empty());
  for (double th = -3.1; th < 3.2; th += 0.37) {
    const TetherState x{th, 2e-4};
    for (const ResistorInput& u : {ResistorInput{false, 545.8}, ResistorInput{true, 0.0}}) {
      for (double t : {0.0, 1234.5}) {
        EXPECT_EQ(a.derivatives(t, x, u).rate_rad_s, b.derivatives(t, x, u).rate_rad_s);
        EXPECT_EQ(a.electrical(t, x, u).current_A, b.electrical(t, x, u).current_A);
        EXPECT_EQ(a.generalized_force_N_m(t, x, u), b.generalized_force_N_m(t, x, u));
        EXPECT_EQ(rk4_step(a, t, x, u, 1.0).rate_rad_s, rk4_step(b, t, x, u, 1.0).rate_rad_s);
      }
    }
  }
}

// A dense plasma: the paper's Eqs. 2-5 (ohmic current, arm L/2) to the OML solution's accuracy.
TEST(OmlPhysics, DensePlasmaIsThePapersPhysics) {
  const Physics o(with_oml(1e18, 1e18)), paper{Params{}};
  EXPECT_EQ(truth_effects(o.params()), std::vector<std::string>{"oml_current"});
  for (double th : {-0.25, -1.4, -2.9, 0.5}) {
    const TetherState x{th, 1e-4};
    for (double res_u : {101.2, 545.8}) {
      const ResistorInput u{false, res_u};
      const double ed = paper.derivatives(0.0, x, u).rate_rad_s -
                        paper.derivatives(0.0, x, ResistorInput{true, 0.0}).rate_rad_s;
      EXPECT_NEAR(o.derivatives(100.0, x, u).rate_rad_s, paper.derivatives(100.0, x, u).rate_rad_s,
                  3e-3 * std::abs(ed));
      const Electrical eo = o.electrical(100.0, x, u), ep = paper.electrical(100.0, x, u);
      EXPECT_EQ(eo.emf_V, ep.emf_V);
      EXPECT_NEAR(eo.current_A, ep.current_A, 2e-3 * std::abs(ep.current_A));
      EXPECT_NEAR(o.generalized_force_N_m(100.0, x, u), paper.generalized_force_N_m(100.0, x, u),
                  3e-3 * std::abs(paper.generalized_force_N_m(100.0, x, u)));
    }
  }
}

// The torque is -B int s I ds of the profile (here by its own call), the force B int I ds; at
// night less current flows than by day; open circuit: none.
TEST(OmlPhysics, TorqueIsTheProfilesMomentAndNightCollectsLess) {
  const Params p = with_oml(1e11, 1e10);
  const Physics ph(p);
  const TetherState x{deg_to_rad(-14.08), 0.0};
  const ResistorInput u{false, 545.8};
  const double w = ph.derived().omega_rad_s;
  const double t_day = 0.0, t_night = std::numbers::pi / w;  // theta1 = 0 (Sun), pi
  const Electrical day = ph.electrical(t_day, x, u), night = ph.electrical(t_night, x, u);
  EXPECT_GT(day.current_A, 2.0 * night.current_A);
  EXPECT_LT(day.current_A, day.emf_V / (545.8 + ph.derived().res_i_ohm));
  const double k = oml_k_A_per_m_sqrtV(1e11, 2.0 * std::sqrt(std::numbers::pi * p.tether.area_m2));
  const OmlProfile pr = oml_profile(day.emf_V, 5000.0, ph.derived().res_i_ohm, 545.8, k);
  const double b = ph.orbit(t_day).field_T;
  EXPECT_NEAR(ph.generalized_force_N_m(t_day, x, u), -b * pr.moment_A_m2, 1e-6 * b * pr.moment_A_m2);
  EXPECT_NEAR(ph.force_N(t_day, x, u), b * pr.integral_A_m, 1e-6 * b * pr.integral_A_m);
  const double acc_ed = ph.derivatives(t_day, x, u).rate_rad_s -
                        ph.derivatives(t_day, x, ResistorInput{true, 0.0}).rate_rad_s;
  EXPECT_NEAR(acc_ed, -b * pr.moment_A_m2 / ph.inertia_kg_m2(), 1e-6 * std::abs(acc_ed));
  EXPECT_EQ(ph.electrical(0.0, x, ResistorInput{true, 0.0}).current_A, 0.0);
}

}  // namespace
}  // namespace tether
