// Offline runs: natural damping (Fig. 4) and the controlled maneuvers (Figs. 5-7) against
// the reference values (the paper and an independent re-implementation).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "common/equilibria.hpp"
#include "common/settle.hpp"
#include "common/simulate.hpp"

namespace tether {
namespace {

constexpr double kDay = 86400.0;
constexpr double kHour = 3600.0;

TEST(NaturalDamping, StillMoreThanOneDegreeOffAfter360Days) {
  const Physics ph(Params{});
  const auto start = equilibria(ph, 101.2);
  ASSERT_EQ(start.size(), 4u);
  const double from = start[2].theta_rad;  // the -82.6 deg equilibrium
  long samples = 0;
  const NaturalResult r = simulate_natural(
      ph, from, 545.8, 400 * kDay, 1e-10, [&](const Sample&) { ++samples; }, 1 * kDay);
  EXPECT_EQ(samples, 401);
  EXPECT_NEAR(rad_to_deg(r.target_theta_rad), -14.070, 0.02);
  // paper: "more than 360 days"; independent: > 1 deg off after 400 days
  EXPECT_GT(r.last_above_1deg_s, 360 * kDay);
  EXPECT_GT(r.last_above_1deg_s, 399 * kDay);
  EXPECT_GT(r.last_above_0p1deg_s, 399 * kDay);
  // independent: last excursion beyond 5 deg at about 235 days; swings up to +30 deg
  EXPECT_NEAR(r.last_above_5deg_s / kDay, 235.0, 3.0);
  EXPECT_NEAR(rad_to_deg(r.max_theta_rad), 30.0, 1.0);
  EXPECT_NEAR(r.min_theta_rad, from, 1e-9);
  EXPECT_GT(r.steps, 10000);
}

// Small oscillations decay like exp(Re(lambda) t), lambda from the linearization.
TEST(NaturalDamping, SmallOscillationDecaysAtTheEigenvalueRate) {
  const Physics ph(Params{});
  const auto eq = equilibria(ph, 545.8);
  ASSERT_EQ(eq.size(), 4u);
  const double target = eq[2].theta_rad;
  const double amp = deg_to_rad(0.4);
  const NaturalResult r = simulate_natural(ph, target - amp, 545.8, 200 * kDay, 1e-9, {}, kDay);
  EXPECT_DOUBLE_EQ(r.target_theta_rad, target);
  EXPECT_EQ(r.last_above_1deg_s, 0.0);  // never 1 deg off
  EXPECT_EQ(r.last_above_5deg_s, 0.0);
  const double expected = std::log(amp / deg_to_rad(0.1)) / -eq[2].eigenvalues[0].real();
  EXPECT_NEAR(r.last_above_0p1deg_s / kDay, expected / kDay, 1.0);  // ~124 days
}

// Halving the tolerance moves the Fig. 4 result by less than 1e-4 deg / 1e-4 day (measured:
// 5e-6 deg, 1e-8 day), and Dormand-Prince agrees with it to the paper's resolution.
TEST(NaturalDamping, Fig4ConvergesWhenTheToleranceIsHalved) {
  const Physics ph(Params{});
  const double from = equilibria(ph, 101.2)[2].theta_rad;
  const NaturalResult a = simulate_natural(ph, from, 545.8, 400 * kDay, 1e-10, {}, kDay);
  const NaturalResult b = simulate_natural(ph, from, 545.8, 400 * kDay, 5e-11, {}, kDay);
  EXPECT_LT(std::abs(rad_to_deg(a.final_theta_rad - b.final_theta_rad)), 1e-4);
  EXPECT_LT(std::abs(a.last_above_5deg_s - b.last_above_5deg_s) / kDay, 1e-4);
  const NaturalResult d =
      simulate_natural(ph, from, 545.8, 400 * kDay, 1e-10, {}, kDay, NaturalMethod::Dopri5);
  EXPECT_LT(std::abs(rad_to_deg(a.final_theta_rad - d.final_theta_rad)), 0.01);
  EXPECT_LT(std::abs(a.last_above_5deg_s - d.last_above_5deg_s) / kDay, 0.01);
  EXPECT_LT(a.steps * 10, d.steps) << "the high-order method takes far fewer steps";
}

// On an ellipse the free swings are chaotic: Dormand-Prince 5(4) at rtol 1e-10 is half a degree
// off after 5 days; the Bulirsch-Stoer run moves by less than 1e-3 deg when rtol is halved
// (measured: 1.5e-4 deg at 1e-12).
TEST(NaturalDamping, ChaoticEllipticRunConvergesWhenTheToleranceIsHalved) {
  Params p;
  p.orbit.eccentricity = 0.01;
  const Physics ph(p);
  const double from = equilibria(Physics(Params{}), 101.2)[2].theta_rad;
  const NaturalResult a = simulate_natural(ph, from, 545.8, 5 * kDay, 1e-12, {}, kDay);
  const NaturalResult b = simulate_natural(ph, from, 545.8, 5 * kDay, 5e-13, {}, kDay);
  EXPECT_LT(std::abs(rad_to_deg(a.final_theta_rad - b.final_theta_rad)), 1e-3);
  const NaturalResult d =
      simulate_natural(ph, from, 545.8, 5 * kDay, 1e-10, {}, kDay, NaturalMethod::Dopri5);
  EXPECT_GT(std::abs(rad_to_deg(a.final_theta_rad - d.final_theta_rad)), 0.1);
}

// Runge-Kutta-Fehlberg 7(8): the Fig. 4 run converges when the tolerance is halved (measured:
// 1.5e-4 deg, Bulirsch-Stoer 5e-6), agrees with Bulirsch-Stoer (2.8e-4 deg at the end of the
// 400 days; Dormand-Prince 5(4) at the same tolerance: 1e-3 deg), and takes far fewer steps
// than Dormand-Prince 5(4) (153,035 against 905,439).
TEST(NaturalDamping, Fehlberg78Fig4ConvergesAndAgreesWithBulirschStoer) {
  const Physics ph(Params{});
  const double from = equilibria(ph, 101.2)[2].theta_rad;
  const auto f = NaturalMethod::Fehlberg78;
  const NaturalResult a = simulate_natural(ph, from, 545.8, 400 * kDay, 1e-10, {}, kDay, f);
  const NaturalResult b = simulate_natural(ph, from, 545.8, 400 * kDay, 5e-11, {}, kDay, f);
  EXPECT_LT(std::abs(rad_to_deg(a.final_theta_rad - b.final_theta_rad)), 1e-3);  // 1.5e-4
  EXPECT_LT(std::abs(a.last_above_5deg_s - b.last_above_5deg_s) / kDay, 1e-4);
  const NaturalResult bs = simulate_natural(ph, from, 545.8, 400 * kDay, 1e-11, {}, kDay);
  EXPECT_LT(std::abs(rad_to_deg(a.final_theta_rad - bs.final_theta_rad)), 1e-3);  // 2.8e-4
  EXPECT_LT(std::abs(a.last_above_5deg_s - bs.last_above_5deg_s) / kDay, 1e-4);
  EXPECT_NEAR(rad_to_deg(a.target_theta_rad), -14.070, 0.02);
  EXPECT_GT(a.last_above_1deg_s, 399 * kDay);
  EXPECT_NEAR(a.last_above_5deg_s / kDay, 235.0, 3.0);
  EXPECT_NEAR(rad_to_deg(a.max_theta_rad), 30.0, 1.0);
  EXPECT_GT(a.steps, 10000);
  EXPECT_LT(a.steps * 4, 905439) << "far fewer steps than Dormand-Prince 5(4)";
}

// The Fehlberg 7(8) dense output (quintic Hermite between step ends) against a step end at the
// same instant: a run that stops at a sample time takes the same steps up to the one that
// contains it and then one shortened step ending there, so its final state is what the
// interpolation approximates (measured at rtol 1e-10: 5.8e-8 rad for theta, 1e-6 of omega for
// the rate, over 2 days of swings of 1.2 rad).
TEST(NaturalDamping, Fehlberg78DenseOutputMatchesAStepEndingAtTheSameInstant) {
  const Physics ph(Params{});
  const double from = equilibria(ph, 101.2)[2].theta_rad;
  const double w = ph.derived().omega_rad_s;
  const double every = 997.0;  // not a multiple of any step
  const auto f = NaturalMethod::Fehlberg78;
  std::vector<Sample> rows;
  simulate_natural(ph, from, 545.8, 2 * kDay, 1e-10, [&](const Sample& s) { rows.push_back(s); },
                   every, f);
  ASSERT_GT(rows.size(), 170u);
  double max_theta = 0, max_rate = 0;
  for (std::size_t k = 1; k < rows.size(); ++k) {
    Sample last{};
    const NaturalResult r = simulate_natural(
        ph, from, 545.8, rows[k].t_s, 1e-10, [&](const Sample& s) { last = s; }, every, f);
    ASSERT_EQ(last.t_s, rows[k].t_s);
    EXPECT_EQ(last.x.theta_rad, r.final_theta_rad);
    max_theta = std::max(max_theta, std::abs(rows[k].x.theta_rad - r.final_theta_rad));
    max_rate = std::max(max_rate, std::abs(rows[k].x.rate_rad_s - last.x.rate_rad_s) / w);
  }
  EXPECT_LT(max_theta, 2e-7);
  EXPECT_LT(max_rate, 4e-6);
  EXPECT_GT(max_theta, 0.0);  // interpolated, not step ends
}

// The Fehlberg 7(8) run decides most steps from bounds of the dense output instead of visiting
// its 60 s check points (and step ends); the result must be that of visiting every one, bit for
// bit: the Fig. 4 run, a decaying swing from 6 deg off, a start at rest beside the target, a
// run that never leaves 0.1 deg, and one towards the -165.94 deg equilibrium. Also against the
// check grid itself: the last time above 5 deg is at or after the last 60 s sample above it.
TEST(NaturalDamping, Fehlberg78ShortcutGivesTheResultOfVisitingEveryCheck) {
  const Physics ph(Params{});
  struct Run {
    double from_rad, res_u_ohm, duration_s, rtol;
  };
  const auto eq = equilibria(ph, 545.8);
  ASSERT_EQ(eq.size(), 4u);
  long skipped_somewhere = 0;
  for (const Run run : {Run{equilibria(ph, 101.2)[2].theta_rad, 545.8, 400 * kDay, 1e-10},
                        Run{eq[2].theta_rad - deg_to_rad(6.0), 545.8, 200 * kDay, 1e-9},
                        Run{eq[2].theta_rad + deg_to_rad(0.5), 545.8, 30 * kDay, 1e-11},
                        Run{eq[2].theta_rad + deg_to_rad(0.05), 545.8, 10 * kDay, 1e-10},
                        Run{eq[0].theta_rad + deg_to_rad(3.0), 545.8, 50 * kDay, 1e-10},
                        Run{deg_to_rad(-60.0), 200.0, 20 * kDay, 1e-8}}) {
    const NaturalResult a = simulate_natural(ph, run.from_rad, run.res_u_ohm, run.duration_s,
                                             run.rtol, {}, kDay, NaturalMethod::Fehlberg78);
    const NaturalResult b = simulate_detail::simulate_natural_rkf78_every_check(
        ph, run.from_rad, run.res_u_ohm, run.duration_s, run.rtol);
    EXPECT_EQ(a.target_theta_rad, b.target_theta_rad);
    EXPECT_EQ(a.last_above_5deg_s, b.last_above_5deg_s);
    EXPECT_EQ(a.last_above_1deg_s, b.last_above_1deg_s);
    EXPECT_EQ(a.last_above_0p1deg_s, b.last_above_0p1deg_s);
    EXPECT_EQ(a.max_theta_rad, b.max_theta_rad);
    EXPECT_EQ(a.min_theta_rad, b.min_theta_rad);
    EXPECT_EQ(a.final_theta_rad, b.final_theta_rad);
    EXPECT_EQ(a.steps, b.steps);
    if (a.last_above_0p1deg_s > 0.0 && a.last_above_0p1deg_s < run.duration_s) ++skipped_somewhere;
  }
  EXPECT_GT(skipped_somewhere, 0) << "some run must settle inside its duration";
  // against the 60 s samples (the same instants and dense output as the checks)
  std::vector<Sample> rows;
  const NaturalResult r =
      simulate_natural(ph, equilibria(ph, 101.2)[2].theta_rad, 545.8, 400 * kDay, 1e-10,
                       [&](const Sample& s) { rows.push_back(s); }, 60.0, NaturalMethod::Fehlberg78);
  double last5 = 0.0, max_theta = -1e9;
  for (const Sample& s : rows) {
    if (std::abs(wrap_angle_rad(s.x.theta_rad - r.target_theta_rad)) > deg_to_rad(5.0)) last5 = s.t_s;
    max_theta = std::max(max_theta, s.x.theta_rad);
  }
  EXPECT_GE(r.last_above_5deg_s, last5);
  EXPECT_GE(r.max_theta_rad, max_theta);
  EXPECT_EQ(r.final_theta_rad, rows.back().x.theta_rad);
}

TEST(NaturalDamping, RejectsBadArguments) {
  const Physics ph(Params{});
  EXPECT_THROW(simulate_natural(ph, 0.1, 545.8, -1.0, 1e-9, {}, 60.0), std::invalid_argument);
  EXPECT_THROW(simulate_natural(ph, 0.1, 545.8, 100.0, 0.0, {}, 60.0), std::invalid_argument);
  EXPECT_THROW(simulate_natural(ph, 0.1, 545.8, 100.0, 1e-9, {}, 0.0), std::invalid_argument);
  EXPECT_THROW(simulate_natural(ph, 0.1, -100.0, 100.0, 1e-9, {}, 10.0), std::invalid_argument);
}

struct Case {
  double from_deg, to_deg, wn;
};

ManeuverResult run(const Case& c, double dt, double hours = 25.0) {
  const Physics ph(Params{});
  return simulate_maneuver(ph, deg_to_rad(c.from_deg), deg_to_rad(c.to_deg),
                           ControlGains::from(1.0, c.wn), hours * kHour, dt, {});
}

// Fig. 6: independent 14.4 h, Res_u 106.5 .. 545.4 Ohm; paper "within 25 h", Res_u > 0.
TEST(Maneuver, Fig6FromMinus82p82SettlesIn14p4Hours) {
  const Case c{-82.82, -14.08, 1.7e-4};
  const ManeuverResult fine = run(c, 0.1);
  EXPECT_NEAR(fine.settle_time_s / kHour, 14.4, 0.05);
  // with the rig's 1 s zero-order hold the loop is slightly slower (14.54 h)
  const ManeuverResult rig = run(c, 1.0);
  EXPECT_NEAR(rig.settle_time_s / kHour, 14.4, 0.2);
  EXPECT_LT(rig.settle_time_s, 25 * kHour);
  for (const ManeuverResult& m : {fine, rig}) {
    EXPECT_TRUE(m.settled);
    EXPECT_NEAR(rad_to_deg(m.final_theta_rad), -14.08, 0.01);
    EXPECT_NEAR(m.min_res_u_ohm, 106.5, 0.2);
    EXPECT_NEAR(m.max_res_u_ohm, 545.4, 0.2);
    EXPECT_EQ(m.saturated_s, 0.0);
    EXPECT_TRUE(m.res_u_in_range);
  }
}

// The settle time is the one definition (SettleTracker) over every step and the final state.
TEST(Maneuver, SettleTimeIsTheSettleTrackersOverEverySample) {
  const Physics ph(Params{});
  const double to = deg_to_rad(-14.08);
  SettleTracker tracker;
  const ManeuverResult m = simulate_maneuver(
      ph, deg_to_rad(-82.82), to, ControlGains::from(1.0, 1.7e-4), 20 * kHour, 1.0,
      [&](const Sample& s) { tracker.add(s.t_s, s.x.theta_rad, to); }, 0.0);
  EXPECT_EQ(m.settle_time_s, tracker.settle_time_s());
  EXPECT_GT(m.settle_time_s, 14 * kHour);
  const ManeuverResult short_run = simulate_maneuver(
      ph, deg_to_rad(-82.82), to, ControlGains::from(1.0, 1.7e-4), 2 * kHour, 1.0, {}, 0.0);
  EXPECT_FALSE(short_run.settled);
  EXPECT_EQ(short_run.settle_time_s, 2 * kHour) << "still outside at the end: the end time";
}

// Fig. 5: independent 15.8 h but Eq. 13 commands Res_u < 0 near -90 deg; clamped it still
// settles (paper: "always positive"; the reference shows it is not).
TEST(Maneuver, Fig5FromMinus165p93ClampsNegativeResistanceAndStillSettles) {
  const Case c{-165.93, -14.08, 1.7e-4};
  const ManeuverResult m = run(c, 1.0);
  EXPECT_LT(m.min_res_u_unclamped_ohm, -1000.0);  // a pole of Eq. 13 lies on the path
  EXPECT_EQ(m.min_res_u_ohm, 0.0);                 // clamped
  EXPECT_GT(m.saturated_s, 0.0);
  EXPECT_LT(m.saturated_s, 600.0);  // only while crossing -90 deg
  EXPECT_FALSE(m.res_u_in_range);
  EXPECT_TRUE(m.settled);
  EXPECT_LT(m.settle_time_s, 25 * kHour);
  EXPECT_NEAR(m.settle_time_s / kHour, 15.8, 0.3);
  EXPECT_LE(m.max_res_u_ohm, Params{}.actuator.res_u_max_ohm);
  // reference: clamped it reaches -14.09 deg by 20 h
  const ManeuverResult at20 = run(c, 1.0, 20.0);
  EXPECT_NEAR(rad_to_deg(at20.final_theta_rad), -14.09, 0.01);
}

TEST(Maneuver, Fig5SaturationIsReportedSampleBySample) {
  // Crossing -90 deg the law first asks for more current than a short gives (Low: Res_u = 0),
  // then, between the sign changes of Eq. 13's denominator and numerator, for a negative
  // conductance (OpenCircuit: no current).
  const Physics ph(Params{});
  const double res_i = ph.derived().res_i_ohm;
  long low = 0, open = 0;
  long rows = 0;
  const ManeuverResult m = simulate_maneuver(
      ph, deg_to_rad(-165.93), deg_to_rad(-14.08), ControlGains::from(1.0, 1.7e-4), 6 * kHour,
      1.0, [&](const Sample& s) {
        ++rows;
        if (s.u.saturation == Saturation::Low) {
          ++low;
          EXPECT_EQ(s.u.command.res_u_ohm, 0.0);
          EXPECT_FALSE(s.u.command.open_circuit);
          EXPECT_LT(s.u.res_u_unclamped_ohm, 0.0);
          EXPECT_GE(s.u.res_u_unclamped_ohm, -res_i);
          EXPECT_NEAR(s.x.theta_rad, deg_to_rad(-90.0), deg_to_rad(1.0));
        } else if (s.u.saturation == Saturation::OpenCircuit) {
          ++open;
          EXPECT_TRUE(s.u.command.open_circuit);
          EXPECT_FALSE(s.u.res_u_unclamped_ohm >= -res_i);  // below -Res_i, or not finite
          EXPECT_NEAR(s.x.theta_rad, deg_to_rad(-90.0), deg_to_rad(1.0));
        }
      });
  EXPECT_EQ(rows, m.steps + 1);
  EXPECT_GT(low, 0);
  EXPECT_GT(open, 0);
  EXPECT_NEAR(static_cast<double>(low + open), m.saturated_s, 1.0);
}

// From above the target (a tether that swung past it, or a maneuver to a lower angle) Eq. 13 asks
// for a NEGATIVE conductance for hours: the ED torque always pushes theta2 down near 0 deg, so it
// cannot brake a tether falling towards the target. Clamped to Res_u = 0 (the largest current)
// that torque went the wrong way and every one of these tumbled (final angles of 1e5 deg); mapped
// to the open circuit (no current), gravity gradient brakes it and they settle.
TEST(Maneuver, FromAboveTheTargetTheNegativeConductanceRequestOpensTheCircuitAndSettles) {
  for (const double from_deg : {1.5, 10.0, 20.0, 30.0}) {
    const ManeuverResult m = run({from_deg, -14.08, 1.7e-4}, 1.0);
    EXPECT_TRUE(m.settled) << from_deg;
    EXPECT_NEAR(rad_to_deg(m.final_theta_rad), -14.08, 0.01) << from_deg;
    EXPECT_LT(m.min_res_u_unclamped_ohm, -Physics(Params{}).derived().res_i_ohm) << from_deg;
    EXPECT_GT(m.saturated_s, 0.0) << from_deg;
    EXPECT_LT(m.settle_time_s, 20 * kHour) << from_deg;
  }
}

// Fig. 7: independent 2.5 h, Res_u 101.6 .. 375.7 Ohm; paper "less time (3 h)".
TEST(Maneuver, Fig7WithWn1e3SettlesIn2p5Hours) {
  const ManeuverResult m = run({-176.0, -100.0, 1e-3}, 0.1, 6.0);
  EXPECT_NEAR(m.settle_time_s / kHour, 2.5, 0.1);
  EXPECT_LT(m.settle_time_s, 3 * kHour);
  EXPECT_NEAR(m.min_res_u_ohm, 101.6, 0.2);
  EXPECT_NEAR(m.max_res_u_ohm, 375.7, 0.3);
  EXPECT_EQ(m.saturated_s, 0.0);
  EXPECT_NEAR(rad_to_deg(m.final_theta_rad), -100.0, 0.01);
}

TEST(Maneuver, SamplesEverySampleIntervalPlusTheLastRow) {
  const Physics ph(Params{});
  long rows = 0;
  double last_t = -1.0;
  const ManeuverResult m = simulate_maneuver(
      ph, deg_to_rad(-30.0), deg_to_rad(-20.0), ControlGains::from(1.0, 1e-3), 1000.0, 1.0,
      [&](const Sample& s) {
        EXPECT_GT(s.t_s, last_t);
        last_t = s.t_s;
        ++rows;
        EXPECT_NEAR(s.e.current_A * s.e.res_total_ohm, s.e.emf_V, 1e-9 * std::abs(s.e.emf_V));
      },
      100.0);
  EXPECT_EQ(rows, 11);
  EXPECT_DOUBLE_EQ(last_t, 1000.0);
  EXPECT_EQ(m.steps, 1000);
}

// The exact law on an ellipse: the paper's -82.82 -> -14.08 maneuver settles within 0.1 deg in
// about 14.5 h (measured: 14.52 h at e = 0.01, 14.23 h at e = 0.05; 14.54 h on the circle).
TEST(Maneuver, ExactLawSettlesThePapersManeuverOnAnEllipse) {
  for (double e : {0.01, 0.05}) {
    Params p;
    p.orbit.eccentricity = e;
    p.model.orbit.eccentricity = e;
    const ManeuverResult m =
        simulate_maneuver(truth_physics(p), model_physics(p), deg_to_rad(-82.82),
                          deg_to_rad(-14.08), ControlGains::from(1.0, 1.7e-4), 25 * kHour, 1.0, {});
    EXPECT_TRUE(m.settled) << e;
    EXPECT_NEAR(m.settle_time_s / kHour, 14.5, 0.4) << e;
    EXPECT_TRUE(m.res_u_in_range) << e;
    EXPECT_EQ(m.saturated_s, 0.0) << e;
  }
}

// A controller that believes the orbit circular does not settle the elliptic truth.
TEST(Maneuver, CircularModelOnAnEllipticTruthDoesNotSettle) {
  Params p;
  p.orbit.eccentricity = 0.01;
  const ManeuverResult m =
      simulate_maneuver(truth_physics(p), model_physics(p), deg_to_rad(-82.82),
                        deg_to_rad(-14.08), ControlGains::from(1.0, 1.7e-4), 25 * kHour, 1.0, {});
  EXPECT_FALSE(m.settled);
}

// Truth = model: the two-Physics form is the one-Physics form, bit for bit.
TEST(Maneuver, TruthAndModelFromEqualParametersGiveTheOnePhysicsResult) {
  const Params p;
  const ControlGains g = ControlGains::from(1.0, 1.7e-4);
  std::vector<Sample> one, two;
  const ManeuverResult a = simulate_maneuver(Physics(p), deg_to_rad(-82.82), deg_to_rad(-14.08), g,
                                             3 * kHour, 1.0, [&](const Sample& s) { one.push_back(s); },
                                             60.0);
  const ManeuverResult b = simulate_maneuver(
      truth_physics(p), model_physics(p), deg_to_rad(-82.82), deg_to_rad(-14.08), g, 3 * kHour,
      1.0, [&](const Sample& s) { two.push_back(s); }, 60.0);
  EXPECT_EQ(a.final_theta_rad, b.final_theta_rad);
  EXPECT_EQ(a.settle_time_s, b.settle_time_s);
  EXPECT_EQ(a.min_res_u_ohm, b.min_res_u_ohm);
  ASSERT_EQ(one.size(), two.size());
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(one[i].x.theta_rad, two[i].x.theta_rad);
    EXPECT_EQ(one[i].u.command.res_u_ohm, two[i].u.command.res_u_ohm);
  }
}

// The plant integrates the truth, the law uses the model: a 10 % longer true tether changes the
// trajectory although the commands start from the same model.
TEST(Maneuver, TheTruthIsIntegratedAndTheModelControls) {
  Params p;
  p.tether.length_m = 5500.0;
  const ControlGains g = ControlGains::from(1.0, 1.7e-4);
  Sample first_mismatch{}, first_model{};
  const ManeuverResult m = simulate_maneuver(
      truth_physics(p), model_physics(p), deg_to_rad(-82.82), deg_to_rad(-14.08), g, 25 * kHour,
      1.0, [&](const Sample& s) { if (s.t_s == 0.0) first_mismatch = s; }, 60.0);
  const ManeuverResult same = simulate_maneuver(
      Physics(Params{}), deg_to_rad(-82.82), deg_to_rad(-14.08), g, 25 * kHour, 1.0,
      [&](const Sample& s) { if (s.t_s == 0.0) first_model = s; }, 60.0);
  EXPECT_EQ(first_mismatch.u.command.res_u_ohm, first_model.u.command.res_u_ohm)
      << "the first command comes from the (unchanged) model";
  EXPECT_NE(m.final_theta_rad, same.final_theta_rad);
}

TEST(Maneuver, RejectsBadArguments) {
  const Physics ph(Params{});
  const ControlGains g = ControlGains::from(1.0, 1e-3);
  EXPECT_THROW(simulate_maneuver(ph, 0.0, 0.1, g, 0.0, 1.0, {}), std::invalid_argument);
  EXPECT_THROW(simulate_maneuver(ph, 0.0, 0.1, g, 10.0, 0.0, {}), std::invalid_argument);
  EXPECT_THROW(simulate_maneuver(ph, NAN, 0.1, g, 10.0, 1.0, {}), std::invalid_argument);
}

}  // namespace
}  // namespace tether
