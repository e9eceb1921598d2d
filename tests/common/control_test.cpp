// Eq. 13 control law, actuator saturation, Eqs. 16-17 gain selection.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "common/control.hpp"
#include "common/equilibria.hpp"
#include "common/simulate.hpp"

namespace tether {
namespace {

TEST(ControlGains, CriticallyDampedFromZetaAndWn) {
  const ControlGains g = ControlGains::from(1.0, 1.7e-4);
  EXPECT_DOUBLE_EQ(g.k1_per_s, 3.4e-4);
  EXPECT_DOUBLE_EQ(g.k2_per_s2, 1.7e-4 * 1.7e-4);
  const ControlGains u = ControlGains::from(0.5, 2.0);
  EXPECT_DOUBLE_EQ(u.k1_per_s, 2.0);
  EXPECT_DOUBLE_EQ(u.k2_per_s2, 4.0);
}

TEST(ControlLaw, FeedbackLinearizesEq10WhenNotSaturated) {
  const Physics ph(Params{});
  const ControlGains g = ControlGains::from(1.0, 1.7e-4);
  const double target = deg_to_rad(-14.08);
  int checked = 0;
  for (double deg = -80.0; deg <= -20.0; deg += 5.0) {
    for (double rate : {0.0, 1e-5, 5e-5}) {
      const TetherState x{deg_to_rad(deg), rate};
      const ControlOutput out = control_law(ph, 0.0, x, target, g);
      if (out.saturation != Saturation::None) continue;
      const double want = -g.k1_per_s * rate - g.k2_per_s2 * (x.theta_rad - target);
      const double got = ph.derivatives(0.0, x, out.command).rate_rad_s;
      EXPECT_NEAR(got, want, 1e-9 * std::abs(want) + 1e-18) << deg << " " << rate;
      ++checked;
    }
  }
  EXPECT_GT(checked, 30);
}

// Eq. 13 exactly as the paper writes it (the circular-orbit law), term by term.
TEST(ControlLaw, OnACircleIsEq13BitForBit) {
  const Physics ph(Params{});
  const Derived& d = ph.derived();
  const double L = 5000.0;
  const double r = 7671.0e3;
  const double w = d.omega_rad_s;
  const double b2 = d.field_T * d.field_T;
  const ControlGains g = ControlGains::from(1.0, 1.7e-4);
  const double target = deg_to_rad(-14.08);
  for (double deg : {-165.93, -82.82, -45.0, -14.08, 10.0}) {
    for (double rate : {0.0, 3e-5, -7e-5}) {
      const TetherState x{deg_to_rad(deg), rate};
      const double s = std::sin(x.theta_rad);
      const double c = std::cos(x.theta_rad);
      const double t1 = 3.0 * b2 * L / (2.0 * d.mass_kg) * r * w * (c + L / (2.0 * r));
      const double t2 = 3.0 * b2 * L * L / (4.0 * d.mass_kg) * rate;
      const double t3 = g.k1_per_s * rate + g.k2_per_s2 * wrap_angle_rad(x.theta_rad - target);
      const double t4 = -3.0 * w * w * s * c;
      const ControlOutput out = control_law(ph, 1234.0, x, target, g);
      EXPECT_EQ(out.term1, t1) << deg;
      EXPECT_EQ(out.term2, t2) << deg;
      EXPECT_EQ(out.term3, t3) << deg;
      EXPECT_EQ(out.term4, t4) << deg;
      EXPECT_EQ(out.res_u_unclamped_ohm, (t1 + t2) / (t3 + t4) - d.res_i_ohm) << deg;
    }
  }
}

// On an ellipse the law inserted into Eq. 9 (Physics::derivatives, written independently) gives
// the linear closed loop exactly, at every point of the orbit.
TEST(ControlLaw, FeedbackLinearizesEq9ExactlyOnAnEllipse) {
  for (double e : {0.01, 0.05, 0.2}) {
    Params p;
    p.orbit.eccentricity = e;
    const Physics ph(p);
    const ControlGains g = ControlGains::from(1.0, 1.7e-4);
    const double target = deg_to_rad(-14.08);
    int checked = 0;
    for (double t : {0.0, 1000.0, 2500.0, 4000.0, 5500.0}) {
      for (double deg = -80.0; deg <= -20.0; deg += 10.0) {
        for (double rate : {0.0, 1e-5, -4e-5}) {
          const TetherState x{deg_to_rad(deg), rate};
          const ControlOutput out = control_law(ph, t, x, target, g);
          if (out.saturation != Saturation::None) continue;
          const double want = -g.k1_per_s * rate - g.k2_per_s2 * (x.theta_rad - target);
          const double got = ph.derivatives(t, x, out.command).rate_rad_s;
          EXPECT_NEAR(got, want, 1e-9 * std::abs(want) + 1e-17) << e << " " << t << " " << deg;
          ++checked;
        }
      }
    }
    EXPECT_GT(checked, 60) << e;
  }
}

// The circle's law applied on an ellipse leaves the orbit's forcing in the loop.
TEST(ControlLaw, TheCircularLawIsNotLinearizingOnAnEllipse) {
  Params pe;
  pe.orbit.eccentricity = 0.05;
  const Physics ellipse(pe);
  const ControlGains g = ControlGains::from(1.0, 1.7e-4);
  const TetherState x{deg_to_rad(-40.0), 0.0};
  const double t = 1000.0;  // rdot != 0
  const ControlOutput exact = control_law(ellipse, t, x, deg_to_rad(-14.08), g);
  const double want = -g.k2_per_s2 * (x.theta_rad - deg_to_rad(-14.08));
  EXPECT_NEAR(ellipse.derivatives(t, x, exact.command).rate_rad_s, want, 1e-9 * std::abs(want));
  // The circular-orbit formula evaluated with the ellipse's r(t), theta1dot(t), B(t):
  const OrbitState o = ellipse.orbit(t);
  const Derived& d = ellipse.derived();
  const double L = 5000.0;
  const double s = std::sin(x.theta_rad), c = std::cos(x.theta_rad);
  const double t1 = 3.0 * o.field_T * o.field_T * L / (2.0 * d.mass_kg) * o.r_m *
                    o.theta1_dot_rad_s * (c + L / (2.0 * o.r_m));
  const double t4 = -3.0 * o.theta1_dot_rad_s * o.theta1_dot_rad_s * s * c;
  const double approx_res_u = t1 / (want + t4) - d.res_i_ohm;
  const double got = ellipse.derivatives(t, x, ResistorInput{false, approx_res_u}).rate_rad_s;
  EXPECT_GT(std::abs(got - want), 0.05 * std::abs(want));
}

TEST(ControlLaw, AtTheTargetEquilibriumCommandsItsInverseResistance) {
  const Physics ph(Params{});
  const double target = deg_to_rad(-14.08);
  const ControlOutput out = control_law(ph, 0.0, {target, 0.0}, target, ControlGains::from(1, 1e-3));
  EXPECT_EQ(out.saturation, Saturation::None);
  EXPECT_NEAR(out.command.res_u_ohm, equilibrium_resistance(ph, target).res_u_ohm, 1e-9);
  EXPECT_EQ(out.term2, 0.0);
  EXPECT_EQ(out.term3, 0.0);
  // term1/term4 - Res_i is the steady resistance (the paper's approximation curve)
  EXPECT_NEAR(out.term1 / out.term4 - ph.derived().res_i_ohm, out.command.res_u_ohm, 1e-9);
}

TEST(ControlLaw, TermsHaveThePapersOrdersOfMagnitude) {
  // Eq. 17: term1 O(1e-4), term4 O(1e-6) for the paper's tether.
  const Physics ph(Params{});
  const ControlOutput out =
      control_law(ph, 0.0, {deg_to_rad(-14.08), 0.0}, deg_to_rad(-14.08), ControlGains::from(1, 1e-4));
  EXPECT_GT(out.term1, 1e-4);
  EXPECT_LT(out.term1, 1e-3);
  EXPECT_GT(out.term4, 1e-7);
  EXPECT_LT(out.term4, 1e-5);
}

TEST(ControlLaw, RequestBetweenMinusResIAndZeroClampsToZeroAndSaysLow) {
  // At rest on -14.08 deg, aimed at -82.82 with a stiff gain: the law asks for more conductance
  // than a short circuit gives (0 < Res_u + Res_i < Res_i); a short circuit is the nearest.
  const Physics ph(Params{});
  const ControlOutput out = control_law(ph, 0.0, {deg_to_rad(-14.08), 0.0}, deg_to_rad(-82.82),
                                        ControlGains::from(1.0, 1e-2));
  EXPECT_LT(out.res_u_unclamped_ohm, 0.0);
  EXPECT_GT(out.res_u_unclamped_ohm, -ph.derived().res_i_ohm);
  EXPECT_EQ(out.saturation, Saturation::Low);
  EXPECT_FALSE(out.command.open_circuit);
  EXPECT_EQ(out.command.res_u_ohm, 0.0);
}

TEST(ControlLaw, NegativeConductanceRequestOpensTheCircuit) {
  // Just past -90 deg the numerator (cos + L/2r) is negative while the denominator is positive:
  // Res_u + Res_i < 0, a torque of the sign no current makes. No current is the nearest; a short
  // circuit (a plain clamp to 0) would give the largest torque of the wrong sign.
  const Physics ph(Params{});
  const ControlOutput out = control_law(ph, 0.0, {deg_to_rad(-90.1), 0.0}, deg_to_rad(-165.93),
                                        ControlGains::from(1.0, 1.7e-4));
  EXPECT_LT(out.res_u_unclamped_ohm, -ph.derived().res_i_ohm);
  EXPECT_EQ(out.saturation, Saturation::OpenCircuit);
  EXPECT_TRUE(out.command.open_circuit);
  EXPECT_EQ(ph.electrical(0.0, {deg_to_rad(-90.1), 0.0}, out.command).current_A, 0.0);
}

TEST(ControlLaw, RequestAboveMaximumClampsToMaximumAndSaysHigh) {
  Params p;
  p.actuator.res_u_max_ohm = 300.0;
  const Physics ph(p);
  const double target = deg_to_rad(-14.08);
  const ControlOutput out = control_law(ph, 0.0, {target, 0.0}, target, ControlGains::from(1, 1e-4));
  EXPECT_NEAR(out.res_u_unclamped_ohm, 545.375, 0.01);
  EXPECT_EQ(out.saturation, Saturation::High);
  EXPECT_EQ(out.command.res_u_ohm, 300.0);
  EXPECT_FALSE(out.command.open_circuit);
}

TEST(ControlLaw, InfiniteRequestOpensTheCircuit) {
  // theta = 0, at rest, no gain: denominator term3 + term4 = 0, numerator > 0: Res = inf.
  const Physics ph(Params{});
  const ControlOutput out = control_law(ph, 0.0, {0.0, 0.0}, 0.0, ControlGains{0.0, 0.0});
  EXPECT_TRUE(std::isinf(out.res_u_unclamped_ohm));
  EXPECT_EQ(out.saturation, Saturation::OpenCircuit);
  EXPECT_TRUE(out.command.open_circuit);
  EXPECT_EQ(ph.electrical(0.0, {0.0, 0.0}, out.command).current_A, 0.0);
}

TEST(ControlLaw, ErrorIsWrappedSoAJumpOf360DegChangesNothing) {
  const Physics ph(Params{});
  const ControlGains g = ControlGains::from(1.0, 1e-3);
  const ControlOutput a = control_law(ph, 0.0, {deg_to_rad(-170.0), 1e-4}, deg_to_rad(-100.0), g);
  const ControlOutput b = control_law(ph, 0.0, {deg_to_rad(190.0), 1e-4}, deg_to_rad(-100.0), g);
  EXPECT_NEAR(a.res_u_unclamped_ohm, b.res_u_unclamped_ohm, 1e-6 * std::abs(a.res_u_unclamped_ohm));
}

// Closed forms of the peaks along the analytic critically damped trajectory (Eq. 16):
// peak |term2| = k2 wn |e0| / e, peak |term3| = wn^2 |e0|.
TEST(GainsWnMax, MatchesClosedFormOfEq16Peaks) {
  const Physics ph(Params{});
  const Derived& d = ph.derived();
  const double k2 = 3.0 * d.field_T * d.field_T * 25e6 / (4.0 * d.mass_kg);
  for (auto [from, to] : {std::pair{-82.82, -14.08}, std::pair{-165.93, -14.08},
                          std::pair{-176.0, -100.0}, std::pair{-30.0, -150.0}}) {
    const GainsReport r = gains_report(ph, deg_to_rad(from), deg_to_rad(to));
    const double e0 = std::abs(deg_to_rad(from - to));
    const double wn2 = r.term1_ref * std::numbers::e / (10.0 * k2 * e0);
    const double wn3 = std::sqrt(r.term4_ref / (10.0 * e0));
    EXPECT_NEAR(r.wn_max_term2_rad_s, wn2, 1e-6 * wn2) << from;
    EXPECT_NEAR(r.wn_max_term3_rad_s, wn3, 1e-6 * wn3) << from;
    EXPECT_DOUBLE_EQ(r.wn_max_rad_s, std::min(wn2, wn3));
    EXPECT_DOUBLE_EQ(gains_wn_max(ph, deg_to_rad(from), deg_to_rad(to)), r.wn_max_rad_s);
  }
}

TEST(GainsWnMax, PaperManeuverGivesAbout1p7e4) {
  const Physics ph(Params{});
  const GainsReport r = gains_report(ph, deg_to_rad(-82.82), deg_to_rad(-14.08));
  // The paper rounds its order-of-magnitude estimate to wn <= 1.7e-4; we get 1.655e-4.
  EXPECT_NEAR(r.wn_max_rad_s, 1.7e-4, 0.05 * 1.7e-4);
  EXPECT_DOUBLE_EQ(r.wn_max_rad_s, r.wn_max_term3_rad_s);  // term3 <= term4/10 binds
  EXPECT_FALSE(r.path_crosses_singular);
  EXPECT_GT(r.min_abs_term1_path, 0.0);
}

TEST(GainsWnMax, Fig5PathCrossesMinus90WhereNoGainGuaranteesPositivity) {
  const Physics ph(Params{});
  const GainsReport r = gains_report(ph, deg_to_rad(-165.93), deg_to_rad(-14.08));
  EXPECT_TRUE(r.path_crosses_singular);
  EXPECT_EQ(r.min_abs_term1_path, 0.0);
  EXPECT_LT(r.min_abs_term4_path, 1e-2 * r.term4_ref);  // passes near sin cos = 0 (sampled)
  EXPECT_GT(r.wn_max_rad_s, 1.4e-4);
  EXPECT_LT(r.wn_max_rad_s, 1.7e-4);
  EXPECT_EQ(gains_wn_max(ph, 0.3, 0.3), 0.0);
}

TEST(GainsWnMax, NumericalCheckKeepsResUInRangeAtWnMaxOnThePaperManeuver) {
  const Physics ph(Params{});
  const double from = deg_to_rad(-82.82);
  const double to = deg_to_rad(-14.08);
  const double wn = gains_wn_max(ph, from, to);
  const ManeuverResult m =
      simulate_maneuver(ph, from, to, ControlGains::from(1.0, wn), 30 * 3600.0, 2.0, {});
  EXPECT_TRUE(m.res_u_in_range);
  EXPECT_EQ(m.saturated_s, 0.0);
  EXPECT_GT(m.min_res_u_unclamped_ohm, 0.0);
  EXPECT_TRUE(m.settled);
}

TEST(GainsWnMax, NumericalCheckFlagsTheFig5CaseAsOutOfRange) {
  const Physics ph(Params{});
  const ManeuverResult m = simulate_maneuver(ph, deg_to_rad(-165.93), deg_to_rad(-14.08),
                                             ControlGains::from(1.0, 1.7e-4), 25 * 3600.0, 2.0, {});
  EXPECT_FALSE(m.res_u_in_range);
  EXPECT_LT(m.min_res_u_unclamped_ohm, 0.0);
}

}  // namespace
}  // namespace tether
