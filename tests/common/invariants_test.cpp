// Physics invariants of Eq. 9/10: energy conservation in open circuit, energy balance with the
// generalized force of Eq. 5, equilibria as fixed points.
#include <gtest/gtest.h>

#include <array>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <cmath>

#include "common/equilibria.hpp"
#include "common/physics.hpp"
#include "common/simulate.hpp"

namespace tether {
namespace {

TEST(LibrationEnergy, ConservedTo1e9Over30DaysInOpenCircuit) {
  const Physics ph(Params{});
  const TetherState x0{deg_to_rad(-60.0), 0.0};
  const double e0 = ph.libration_energy(x0);
  double max_rel = 0.0;
  double min_theta = 0.0;
  double max_theta = -10.0;
  int observed = 0;
  const AdaptiveRun run = integrate_adaptive(
      ph, x0, ResistorInput{true, 0.0}, 0.0, 30.0 * 86400.0, 1e-13, AdaptiveMethod::Fehlberg78,
      [&](double, const TetherState& x) {
        max_rel = std::max(max_rel, std::abs(ph.libration_energy(x) - e0) / e0);
        min_theta = std::min(min_theta, x.theta_rad);
        max_theta = std::max(max_theta, x.theta_rad);
        ++observed;
      },
      600.0);
  EXPECT_GT(observed, 4000);
  EXPECT_GT(run.steps, 1000);
  // It librates between -60 and +60 deg ...
  EXPECT_LT(min_theta, deg_to_rad(-59.0));
  EXPECT_GT(max_theta, deg_to_rad(59.0));
  // ... without gaining or losing energy.
  EXPECT_LT(max_rel, 1e-9);
}

// With current flowing, d/dt (1/2 thetadot^2 + 3/2 w^2 sin^2 theta) = thetadot F_theta2 / I,
// F_theta2 from Eq. 5 (generalized_force_N_m), I = m_c L^2 / 3. Integrate the work alongside
// the motion and compare with the energy change.
TEST(LibrationEnergy, ChangesAtThePowerOfTheGeneralizedForce) {
  const Physics ph(Params{});
  const ResistorInput u{false, 545.8};
  using State = std::array<double, 3>;  // theta, rate, work per unit inertia
  auto sys = [&](const State& s, State& d, double t) {
    const TetherState x{s[0], s[1]};
    const TetherState dx = ph.derivatives(t, x, u);
    d[0] = dx.theta_rad;
    d[1] = dx.rate_rad_s;
    d[2] = s[1] * ph.generalized_force_N_m(t, x, u) / ph.inertia_kg_m2();
  };
  boost::numeric::odeint::runge_kutta4<State> rk4;
  State s{deg_to_rad(-82.59), 0.0, 0.0};
  const double e0 = ph.libration_energy({s[0], s[1]});
  const double dt = 2.0;
  for (int i = 0; i < 2 * 86400 / 2; ++i) rk4.do_step(sys, s, dt * i, dt);
  const double de = ph.libration_energy({s[0], s[1]}) - e0;
  // The drag removed a visible part of the energy (the energy of a swing around -14 deg) ...
  EXPECT_LT(de, -0.01 * e0);
  // ... and exactly the work of the generalized force.
  EXPECT_NEAR(de, s[2], 1e-7 * std::abs(de));
  // The inertia matters: using the wrong one would fail.
  EXPECT_DOUBLE_EQ(ph.inertia_kg_m2(), ph.derived().mass_kg * 5000.0 * 5000.0 / 3.0);
}

TEST(LibrationEnergy, DissipatedElectricalPowerBoundsTheMechanicalLoss) {
  // Electrical energy I^2 Res comes from the orbit and the libration; the generalized-force power
  // is the part taken from the libration. At an instant with rate 0 the libration loses nothing.
  const Physics ph(Params{});
  const TetherState x{deg_to_rad(-30.0), 0.0};
  const ResistorInput u{false, 200.0};
  EXPECT_GT(ph.electrical(0.0, x, u).power_W, 0.0);
  EXPECT_EQ(x.rate_rad_s * ph.generalized_force_N_m(0.0, x, u), 0.0);
}

TEST(Equilibria, AreFixedPointsOfTheEquationOfMotion) {
  const Physics ph(Params{});
  const double scale = 3.0 * ph.derived().omega_rad_s * ph.derived().omega_rad_s;
  int n = 0;
  for (double res_u : {0.0, 50.0, 101.2, 143.0, 200.0, 545.8, 1000.0, 5000.0}) {
    for (const Equilibrium& e : equilibria(ph, res_u)) {
      const ResistorInput u{false, res_u};
      const TetherState x{e.theta_rad, 0.0};
      EXPECT_NEAR(ph.derivatives(0.0, x, u).rate_rad_s, 0.0, 1e-12 * scale) << res_u;
      EXPECT_NEAR(ph.derivatives(777.0, x, u).rate_rad_s, 0.0, 1e-12 * scale) << res_u;
      EXPECT_EQ(ph.derivatives(0.0, x, u).theta_rad, 0.0);
      ++n;
    }
  }
  EXPECT_GE(n, 8 * 2);
}

TEST(Equilibria, StableOnesStayPutUnstableOnesDepart) {
  const Physics ph(Params{});
  const ResistorInput u{false, 545.8};
  for (const Equilibrium& e : equilibria(ph, 545.8)) {
    TetherState x{e.theta_rad + 1e-6, 0.0};
    for (int i = 0; i < 20000; ++i) x = rk4_step(ph, 1.0 * i, x, u, 1.0);
    const double dev = std::abs(wrap_angle_rad(x.theta_rad - e.theta_rad));
    if (e.stable) {
      EXPECT_LT(dev, 2e-6) << rad_to_deg(e.theta_rad);
    } else {
      EXPECT_GT(dev, 1e-3) << rad_to_deg(e.theta_rad);
    }
  }
}

}  // namespace
}  // namespace tether
