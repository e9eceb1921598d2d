#include "plant/plant.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "common/equilibria.hpp"

namespace tether::plant {
namespace {

Params defaults() { return Params{}; }

TEST(Plant, DerivativesAreThePhysicsDerivatives) {
  const Params p = defaults();
  const Plant plant(p, deg_to_rad(-40.0), ResistorInput{false, 300.0});
  const Physics ph(p);
  for (double th : {-2.0, -0.5, 0.3, 1.2}) {
    const TetherState x{th, 1e-4};
    const ResistorInput u{false, 250.0};
    const TetherState a = plant.derivatives(123.0, x, u);
    const TetherState b = ph.derivatives(123.0, x, u);
    EXPECT_EQ(a.theta_rad, b.theta_rad);
    EXPECT_EQ(a.rate_rad_s, b.rate_rad_s);
  }
}

TEST(Plant, StepIsFixedRk4AtPlantStep) {
  Params p = defaults();
  p.plant.step_s = 0.5;
  const ResistorInput u{false, 400.0};
  Plant plant(p, deg_to_rad(-60.0), u);
  plant.step(10.0);
  const Physics ph(p);
  TetherState x{deg_to_rad(-60.0), 0.0};
  double t = 0.0;
  for (int i = 0; i < 20; ++i) {
    x = rk4_step(ph, t, x, u, 0.5);
    t += 0.5;
  }
  EXPECT_EQ(plant.state().substeps, 20u);
  EXPECT_DOUBLE_EQ(plant.state().t_s, 10.0);
  EXPECT_DOUBLE_EQ(plant.state().x.theta_rad, x.theta_rad);
  EXPECT_DOUBLE_EQ(plant.state().x.rate_rad_s, x.rate_rad_s);
}

TEST(Plant, StepShortensTheLastSubstepToHitTheRequestedTime) {
  Params p = defaults();
  p.plant.step_s = 1.0;
  Plant plant(p, -0.5, ResistorInput{true, 0.0});
  plant.step(2.5);
  EXPECT_EQ(plant.state().substeps, 3u);
  EXPECT_DOUBLE_EQ(plant.state().t_s, 2.5);
  plant.step(0.0);
  plant.step(-1.0);
  EXPECT_EQ(plant.state().substeps, 3u);
}

TEST(Plant, OpenCircuitCircularOrbitConservesLibrationEnergy) {
  const Params p = defaults();
  Plant plant(p, deg_to_rad(-50.0), ResistorInput{true, 0.0});
  const double e0 = plant.physics().libration_energy(plant.state().x);
  double max_rel = 0.0;
  for (int i = 0; i < 3600; ++i) {
    plant.step(1.0);
    const double e = plant.physics().libration_energy(plant.state().x);
    max_rel = std::max(max_rel, std::abs(e - e0) / e0);
  }
  EXPECT_LT(max_rel, 1e-9);
  // and it actually moved (swinging about -90 deg is not a rest state from -50 deg)
  EXPECT_GT(std::abs(plant.state().x.theta_rad - deg_to_rad(-50.0)), 0.1);
}

TEST(Plant, EquilibriumWithItsResistanceStaysPut) {
  const Params p = defaults();
  const Physics ph(p);
  const double th = deg_to_rad(-14.08);
  const ResistorInput u = equilibrium_input(ph, th);
  ASSERT_FALSE(u.open_circuit);
  EXPECT_NEAR(u.res_u_ohm, 545.38, 0.5);  // the equilibrium resistance of -14.08 deg (README)
  Plant plant(p, th, u);
  for (int i = 0; i < 7200; ++i) plant.step(1.0);
  EXPECT_NEAR(plant.state().x.theta_rad, th, 1e-8);
}

TEST(Plant, EllipticOrbitDiffersFromCircularAndFollowsPhysics) {
  Params pe = defaults();
  pe.orbit.eccentricity = 0.05;
  const ResistorInput u{true, 0.0};
  Plant circ(defaults(), -0.3, u);
  Plant ell(pe, -0.3, u);
  const Physics ph(pe);
  TetherState x{-0.3, 0.0};
  for (int i = 0; i < 600; ++i) {
    circ.step(1.0);
    ell.step(1.0);
    x = rk4_step(ph, static_cast<double>(i), x, u, 1.0);
  }
  EXPECT_DOUBLE_EQ(ell.state().x.theta_rad, x.theta_rad);
  EXPECT_GT(std::abs(ell.state().x.theta_rad - circ.state().x.theta_rad), 1e-4);
}

// ---------------------------------------------------------------- actuator
TEST(Actuator, RejectsNanNegativeAndInfiniteAndHoldsTheLastValid) {
  ActuatorParams ap;
  ap.res_u_max_ohm = 1000.0;
  ActuatorModel a(ap, ResistorInput{false, 100.0});
  EXPECT_TRUE(a.command({false, 200.0}, 1.0));
  EXPECT_FALSE(a.command({false, std::nan("")}, 2.0));
  EXPECT_FALSE(a.command({false, -1.0}, 2.0));
  EXPECT_FALSE(a.command({false, INFINITY}, 2.0));
  EXPECT_EQ(a.status().accepted, 1u);
  EXPECT_EQ(a.status().rejected, 3u);
  EXPECT_DOUBLE_EQ(a.status().last_setpoint_s, 1.0);
  const ResistorInput u = a.advance(2.0, 1.0);
  EXPECT_FALSE(u.open_circuit);
  EXPECT_DOUBLE_EQ(u.res_u_ohm, 200.0);
  EXPECT_TRUE(a.command({false, 0.0}, 3.0));
  EXPECT_TRUE(a.command({false, 1000.0}, 3.0));  // closed range
  EXPECT_TRUE(a.command({true, 0.0}, 3.0));
  EXPECT_TRUE(a.advance(3.0, 1.0).open_circuit);
}

TEST(Actuator, ClampsAboveTheMaximumAndFlagsIt) {
  ActuatorParams ap;
  ap.res_u_max_ohm = 1000.0;
  ActuatorModel a(ap, ResistorInput{false, 100.0});
  EXPECT_TRUE(a.command({false, 1500.0}, 1.0));
  EXPECT_TRUE(a.status().res_clamped);
  EXPECT_EQ(a.status().clamped, 1u);
  EXPECT_DOUBLE_EQ(a.advance(1.0, 1.0).res_u_ohm, 1000.0);
  EXPECT_TRUE(a.command({false, 900.0}, 2.0));
  EXPECT_FALSE(a.status().res_clamped);
  EXPECT_DOUBLE_EQ(a.advance(2.0, 1.0).res_u_ohm, 900.0);
}

TEST(Actuator, QuantizesToTheNearestStep) {
  ActuatorParams ap;
  ap.quantization_ohm = 10.0;
  ActuatorModel a(ap, ResistorInput{false, 0.0});
  a.command({false, 544.9}, 0.0);
  EXPECT_DOUBLE_EQ(a.advance(0.0, 1.0).res_u_ohm, 540.0);
  a.command({false, 545.1}, 1.0);
  EXPECT_DOUBLE_EQ(a.advance(1.0, 1.0).res_u_ohm, 550.0);
}

TEST(Actuator, SlewLimitBoundsTheChangePerSimulationSecond) {
  ActuatorParams ap;
  ap.slew_ohm_per_s = 10.0;
  ActuatorModel a(ap, ResistorInput{false, 100.0});
  a.command({false, 600.0}, 0.0);
  std::vector<double> v;
  for (int i = 0; i < 60; ++i) v.push_back(a.advance(i, 1.0).res_u_ohm);
  EXPECT_DOUBLE_EQ(v[0], 110.0);
  EXPECT_DOUBLE_EQ(v[9], 200.0);
  EXPECT_DOUBLE_EQ(v[49], 600.0);
  EXPECT_DOUBLE_EQ(v[59], 600.0);
  for (size_t i = 1; i < v.size(); ++i) EXPECT_LE(v[i] - v[i - 1], 10.0 + 1e-12);
  // smaller substeps give the same rate
  ActuatorModel b(ap, ResistorInput{false, 100.0});
  b.command({false, 50.0}, 0.0);
  EXPECT_DOUBLE_EQ(b.advance(0.0, 0.5).res_u_ohm, 95.0);
  EXPECT_DOUBLE_EQ(b.advance(0.5, 0.5).res_u_ohm, 90.0);
}

TEST(Actuator, FlagsSetpointLossAfterTheTimeoutAndKeepsHolding) {
  ActuatorParams ap;
  ap.setpoint_timeout_s = 30.0;
  ActuatorModel a(ap, ResistorInput{false, 100.0});
  a.command({false, 300.0}, 10.0);
  a.check_timeout(40.0);
  EXPECT_FALSE(a.status().setpoint_lost);  // exactly the timeout: not yet
  a.check_timeout(40.5);
  EXPECT_TRUE(a.status().setpoint_lost);
  EXPECT_EQ(a.status().loss_events, 1u);
  EXPECT_DOUBLE_EQ(a.advance(41.0, 1.0).res_u_ohm, 300.0);  // hold last
  a.check_timeout(100.0);
  EXPECT_EQ(a.status().loss_events, 1u);  // an edge, not a level
  a.command({false, 320.0}, 101.0);
  EXPECT_FALSE(a.status().setpoint_lost);
  a.check_timeout(140.0);
  EXPECT_TRUE(a.status().setpoint_lost);
  EXPECT_EQ(a.status().loss_events, 2u);
  // rejected setpoints do not refresh the timeout
  ActuatorModel b(ap, ResistorInput{false, 100.0});
  b.command({false, -5.0}, 29.0);
  b.check_timeout(31.0);
  EXPECT_TRUE(b.status().setpoint_lost);
  EXPECT_FALSE(b.status().have_setpoint);
}

TEST(Actuator, FaultsOverrideTheCommandUntilCleared) {
  const Params p = defaults();
  Plant plant(p, -0.5, ResistorInput{false, 300.0});
  plant.set_actuator_fault(ActuatorFault::StuckAt, 777.0, 0.0);
  plant.command({false, 200.0});
  plant.step(1.0);
  EXPECT_DOUBLE_EQ(plant.actuator().applied.res_u_ohm, 777.0);
  plant.set_actuator_fault(ActuatorFault::StuckOpen, 0.0, 0.0);
  EXPECT_TRUE(plant.actuator().applied.open_circuit);
  EXPECT_EQ(plant.electrical().current_A, 0.0);
  plant.set_actuator_fault(ActuatorFault::None, 0.0, 0.0);
  EXPECT_FALSE(plant.actuator().applied.open_circuit);
  EXPECT_DOUBLE_EQ(plant.actuator().applied.res_u_ohm, 200.0);
  EXPECT_NE(plant.electrical().current_A, 0.0);
}

TEST(Actuator, TimedFaultExpiresAfterItsSimulationDuration) {
  Plant plant(defaults(), -0.5, ResistorInput{false, 300.0});
  plant.set_actuator_fault(ActuatorFault::StuckOpen, 0.0, 5.0);
  plant.step(4.0);
  EXPECT_TRUE(plant.actuator().applied.open_circuit);
  plant.step(2.0);
  EXPECT_EQ(plant.actuator_fault().kind, ActuatorFault::None);
  EXPECT_FALSE(plant.actuator().applied.open_circuit);
}

// ---------------------------------------------------------------- sensor
struct Stats {
  double mean, sd;
};
Stats stats(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return {m, std::sqrt(s / static_cast<double>(v.size() - 1))};
}

TEST(Sensor, NoiseIsSeededReproducibleAndHasTheConfiguredMoments) {
  SensorParams sp;
  sp.theta_noise_rad = 1e-3;
  sp.rate_noise_rad_s = 1e-6;
  sp.theta_bias_rad = 2e-3;
  sp.seed = 42;
  SensorModel a(sp), b(sp);
  sp.seed = 43;
  SensorModel c(sp);
  const TetherState x{-0.5, 1e-5};
  std::vector<double> th, rt;
  bool all_same = true, any_diff = false;
  for (int i = 0; i < 20000; ++i) {
    const auto ra = a.read(i, x), rb = b.read(i, x), rc = c.read(i, x);
    ASSERT_TRUE(ra && rb && rc);
    all_same = all_same && ra->theta_rad == rb->theta_rad && ra->rate_rad_s == rb->rate_rad_s;
    any_diff = any_diff || ra->theta_rad != rc->theta_rad;
    th.push_back(ra->theta_rad);
    rt.push_back(ra->rate_rad_s);
  }
  EXPECT_TRUE(all_same);
  EXPECT_TRUE(any_diff);
  const Stats s1 = stats(th), s2 = stats(rt);
  EXPECT_NEAR(s1.mean, -0.5 + 2e-3, 4 * 1e-3 / std::sqrt(20000.0));
  EXPECT_NEAR(s1.sd, 1e-3, 0.03e-3);
  EXPECT_NEAR(s2.mean, 1e-5, 4 * 1e-6 / std::sqrt(20000.0));
  EXPECT_NEAR(s2.sd, 1e-6, 0.03e-6);
}

// An initial rate: at the equilibrium the tether drifts at that rate (the acceleration is
// second order in the small displacement), and the rest start is unchanged.
TEST(Plant, StartsWithTheGivenInitialRate) {
  const Params p = defaults();
  const double th0 = -0.5, w0 = 1e-5;
  const Physics ph(p);
  Plant still(p, th0, equilibrium_input(ph, th0));
  Plant moving(p, th0, equilibrium_input(ph, th0));
  moving.set_initial_rate(w0);
  EXPECT_EQ(moving.state().x.rate_rad_s, w0);
  EXPECT_EQ(still.state().x.rate_rad_s, 0.0);
  still.step(10.0);
  moving.step(10.0);
  EXPECT_NEAR(still.state().x.theta_rad, th0, 1e-12);
  EXPECT_NEAR(moving.state().x.theta_rad - th0, w0 * 10.0, 1e-3 * w0 * 10.0);
}

// The stream is two normals per reading whatever the noise: zero-noise readings skip their
// draws, and a later NoiseBurst (or noisy reading) uses the same numbers as with every draw made.
TEST(Sensor, ZeroNoiseReadingsKeepTheStreamOfTwoDrawsPerReading) {
  SensorParams sp;
  sp.seed = 99;
  std::mt19937_64 ref_rng(99);
  std::normal_distribution<double> ref_normal(0.0, 1.0);
  std::vector<double> ref(2 * 400);
  for (double& v : ref) v = ref_normal(ref_rng);
  const TetherState x{-0.5, 1e-5};
  SensorModel quiet(sp);
  for (int i = 0; i < 300; ++i) {
    const auto r = quiet.read(i, x);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->theta_rad, x.theta_rad);
  }
  quiet.set_fault({SensorFault::NoiseBurst, 0.05, 0, false});
  for (int i = 300; i < 400; ++i) {
    const auto r = quiet.read(i, x);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->theta_rad, wrap_angle_rad(x.theta_rad + 0.0 + 0.0 * ref[2 * i] + 0.05 * ref[2 * i]))
        << i;
    EXPECT_EQ(r->rate_rad_s, x.rate_rad_s + 0.0 + 0.0 * ref[2 * i + 1] + 0.05e-3 * ref[2 * i + 1]) << i;
  }
  sp.theta_noise_rad = 1e-3;
  SensorModel noisy(sp);
  for (int i = 0; i < 400; ++i) {
    const auto r = noisy.read(i, x);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->theta_rad, wrap_angle_rad(x.theta_rad + 0.0 + 1e-3 * ref[2 * i])) << i;
  }
}

TEST(Sensor, NoiseFreeReadingIsTheWrappedTruthAndQuantizationRounds) {
  SensorParams sp;
  SensorModel a(sp);
  const auto r = a.read(5.0, TetherState{-0.25 - 2 * std::numbers::pi, 3e-5});
  ASSERT_TRUE(r);
  EXPECT_NEAR(r->theta_rad, -0.25, 1e-12);
  EXPECT_DOUBLE_EQ(r->rate_rad_s, 3e-5);
  EXPECT_DOUBLE_EQ(r->t_s, 5.0);
  sp.theta_quantization_rad = 0.01;
  sp.rate_quantization_rad_s = 1e-5;
  SensorModel q(sp);
  const auto rq = q.read(0.0, TetherState{-0.2468, 2.6e-5});
  ASSERT_TRUE(rq);
  EXPECT_NEAR(rq->theta_rad, -0.25, 1e-12);
  EXPECT_NEAR(rq->rate_rad_s, 3e-5, 1e-15);
}

TEST(Sensor, EachFaultShapesTheReadingAndClears) {
  SensorParams sp;
  SensorModel s(sp);
  const TetherState x{-0.5, 1e-5};
  ASSERT_TRUE(s.read(0, x));  // healthy reading remembered
  s.set_fault({SensorFault::StuckAt, -1.0, 0, false});
  auto r = s.read(1, TetherState{-0.4, 0.0});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->theta_rad, -1.0);
  EXPECT_TRUE(r->faulted);
  s.set_fault({SensorFault::StuckHold, 0, 0, false});
  r = s.read(2, TetherState{-0.3, 0.0});
  EXPECT_EQ(r->theta_rad, -0.5);
  EXPECT_EQ(r->rate_rad_s, 1e-5);
  s.set_fault({SensorFault::BiasStep, 0.1, 0, false});
  EXPECT_NEAR(s.read(3, x)->theta_rad, -0.4, 1e-12);
  s.set_fault({SensorFault::NotANumber, 0, 0, false});
  EXPECT_TRUE(std::isnan(s.read(4, x)->theta_rad));
  s.set_fault({SensorFault::OutOfRange, 10.0, 0, false});
  EXPECT_EQ(s.read(5, x)->theta_rad, 10.0);
  s.set_fault({SensorFault::Dropout, 0, 0, false});
  EXPECT_FALSE(s.read(6, x).has_value());
  s.set_fault({SensorFault::NoiseBurst, 0.05, 0, false});
  std::vector<double> th;
  for (int i = 0; i < 2000; ++i) th.push_back(s.read(7 + i, x)->theta_rad);
  EXPECT_NEAR(stats(th).sd, 0.05, 0.005);
  s.set_fault({SensorFault::Dropout, 0, 3000.0, true});
  EXPECT_FALSE(s.read(2999.0, x).has_value());
  r = s.read(3000.0, x);
  ASSERT_TRUE(r);
  EXPECT_FALSE(r->faulted);
  EXPECT_EQ(s.fault().kind, SensorFault::None);
}

TEST(Plant, SensorFaultThroughThePlantUsesItsClock) {
  Plant plant(defaults(), -0.5, ResistorInput{false, 300.0});
  plant.step(10.0);
  plant.set_sensor_fault(SensorFault::Dropout, 0.0, 3.0);
  EXPECT_FALSE(plant.sense().has_value());
  plant.step(2.0);
  EXPECT_FALSE(plant.sense().has_value());
  plant.step(1.0);
  EXPECT_TRUE(plant.sense().has_value());
}

TEST(Plant, FallsBackToOpenCircuitWhereNoEquilibriumResistanceExists) {
  const Physics ph(defaults());
  // +45 deg is not an equilibrium for any positive resistance (only near +90 unstable ones)
  const ResistorInput u = equilibrium_input(ph, deg_to_rad(45.0));
  EXPECT_TRUE(u.open_circuit);
}

}  // namespace
}  // namespace tether::plant
