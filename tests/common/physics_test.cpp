// Eq. 2, 3, 5, 9, 10 and the Kepler orbit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <vector>

#include "common/physics.hpp"

namespace tether {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(WrapAngle, MapsIntoHalfOpenIntervalMinusPiToPi) {
  EXPECT_DOUBLE_EQ(wrap_angle_rad(kPi), kPi);
  EXPECT_DOUBLE_EQ(wrap_angle_rad(-kPi), kPi);
  EXPECT_NEAR(wrap_angle_rad(3.0 * kPi / 2.0), -kPi / 2.0, 1e-15);
  EXPECT_NEAR(wrap_angle_rad(-7.0), -7.0 + 2.0 * kPi, 1e-15);
  EXPECT_DOUBLE_EQ(wrap_angle_rad(0.25), 0.25);
  for (double a = -20.0; a < 20.0; a += 0.37) {
    const double w = wrap_angle_rad(a);
    EXPECT_GT(w, -kPi);
    EXPECT_LE(w, kPi);
    EXPECT_NEAR(std::remainder(w - a, 2.0 * kPi), 0.0, 1e-12);
  }
}

// The inline near-range path returns exactly what remainder() gives, at the boundaries, next
// to them and over a dense sweep of both branches and beyond.
TEST(WrapAngle, NearRangeIsBitIdenticalToRemainder) {
  std::vector<double> a = {0.0, -0.0, kPi, -kPi, 2.0 * kPi, -2.0 * kPi, 3.0 * kPi, -3.0 * kPi,
                           9.0, -9.0, 1e-300, -1e-300, 1e6, -1e6,
                           std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity()};
  for (const double b : {kPi, -kPi, 2.0 * kPi, -2.0 * kPi, 3.0 * kPi, -3.0 * kPi, 9.0, -9.0}) {
    double up = b, down = b;
    for (int i = 0; i < 4; ++i) {
      up = std::nextafter(up, 100.0);
      down = std::nextafter(down, -100.0);
      a.push_back(up);
      a.push_back(down);
    }
  }
  for (double x = -12.0; x < 12.0; x += 1.0 / 4099.0) a.push_back(x);
  for (const double x : a) {
    const double fast = wrap_angle_rad(x);
    const double ref = wrap_angle_remainder_rad(x);
    ASSERT_EQ(std::memcmp(&fast, &ref, sizeof fast), 0) << "a = " << x;
  }
  EXPECT_TRUE(std::isnan(wrap_angle_rad(std::numeric_limits<double>::quiet_NaN())));
}

TEST(Electrical, EmfMatchesEq2OnCircularOrbit) {
  const Physics ph(Params{});
  const Derived& d = ph.derived();
  const TetherState x{deg_to_rad(-14.08), 1e-4};
  const Electrical e = ph.electrical(0.0, x, ResistorInput{false, 545.8});
  const double L = 5000.0;
  const double r = 7671e3;
  const double expected =
      d.field_T * L *
      (r * d.omega_rad_s * std::cos(x.theta_rad) + L / 2.0 * (d.omega_rad_s + x.rate_rad_s));
  EXPECT_NEAR(e.emf_V, expected, 1e-12 * std::abs(expected));
  // about 600 V for a 5 km tether at 7.2 km/s in 17 uT
  EXPECT_GT(e.emf_V, 500.0);
  EXPECT_LT(e.emf_V, 700.0);
}

TEST(Electrical, CurrentIsEmfOverTotalResistanceAndPowerIsI2R) {
  const Physics ph(Params{});
  const TetherState x{deg_to_rad(-40.0), -2e-4};
  const Electrical e = ph.electrical(100.0, x, ResistorInput{false, 200.0});
  const double res = 200.0 + ph.derived().res_i_ohm;
  EXPECT_DOUBLE_EQ(e.res_total_ohm, res);
  EXPECT_NEAR(e.current_A, e.emf_V / res, 1e-15);
  EXPECT_NEAR(e.power_W, e.current_A * e.current_A * res, 1e-12 * e.power_W);
  EXPECT_NEAR(e.power_W, e.emf_V * e.current_A, 1e-12 * e.power_W);
}

TEST(Electrical, OpenCircuitCarriesNoCurrentNorForce) {
  const Physics ph(Params{});
  const TetherState x{deg_to_rad(-14.08), 3e-4};
  const ResistorInput open{true, 123.0};
  const Electrical e = ph.electrical(0.0, x, open);
  EXPECT_GT(e.emf_V, 0.0);  // the emf is still induced
  EXPECT_EQ(e.current_A, 0.0);
  EXPECT_EQ(e.power_W, 0.0);
  EXPECT_TRUE(std::isinf(e.res_total_ohm));
  EXPECT_EQ(ph.force_N(0.0, x, open), 0.0);
  EXPECT_EQ(ph.generalized_force_N_m(0.0, x, open), 0.0);
}

TEST(Force, Eq3IsBLITimesCurrentAndEq5IsMinusFLOver2) {
  const Physics ph(Params{});
  const TetherState x{deg_to_rad(-100.0), 5e-5};
  const ResistorInput u{false, 101.2};
  const Electrical e = ph.electrical(0.0, x, u);
  const double F = ph.force_N(0.0, x, u);
  EXPECT_NEAR(F, ph.derived().field_T * 5000.0 * e.current_A, 1e-12 * std::abs(F));
  EXPECT_NEAR(ph.generalized_force_N_m(0.0, x, u), -F * 2500.0, 1e-9 * std::abs(F) * 2500.0);
}

TEST(Force, IncreasingResistanceWeakensTheForce) {
  const Physics ph(Params{});
  const TetherState x{deg_to_rad(-30.0), 0.0};
  const double f1 = std::abs(ph.force_N(0.0, x, ResistorInput{false, 100.0}));
  const double f2 = std::abs(ph.force_N(0.0, x, ResistorInput{false, 1000.0}));
  EXPECT_NEAR(f1 / f2, (1000.0 + ph.derived().res_i_ohm) / (100.0 + ph.derived().res_i_ohm), 1e-12);
}

TEST(EquationOfMotion, Eq9ReducesToEq10OnCircularOrbit) {
  const Physics ph(Params{});
  ASSERT_TRUE(ph.circular());
  const double scale = 3.0 * ph.derived().omega_rad_s * ph.derived().omega_rad_s;
  int checked = 0;
  for (double th = -kPi; th <= kPi; th += 0.05) {
    for (double rate : {-1e-3, -1e-5, 0.0, 2e-4}) {
      for (const ResistorInput& u :
           {ResistorInput{true, 0.0}, ResistorInput{false, 0.0}, ResistorInput{false, 545.8}}) {
        const TetherState x{th, rate};
        const TetherState a = ph.derivatives(1234.5, x, u);
        const TetherState b = ph.derivatives_circular(x, u);
        EXPECT_EQ(a.theta_rad, b.theta_rad);
        EXPECT_NEAR(a.rate_rad_s, b.rate_rad_s, 1e-11 * scale) << th << " " << rate;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 1000);
}

TEST(EquationOfMotion, GravityGradientRestoresTowardsLocalVerticalInOpenCircuit) {
  const Physics ph(Params{});
  const double w2 = ph.derived().omega_rad_s * ph.derived().omega_rad_s;
  const ResistorInput open{true, 0.0};
  const double th = 0.1;
  EXPECT_NEAR(ph.derivatives(0.0, {th, 0.0}, open).rate_rad_s,
              -3.0 * w2 * std::sin(th) * std::cos(th), 1e-9 * w2);
  EXPECT_LT(ph.derivatives(0.0, {0.1, 0.0}, open).rate_rad_s, 0.0);
  EXPECT_GT(ph.derivatives(0.0, {-0.1, 0.0}, open).rate_rad_s, 0.0);
}

TEST(EquationOfMotion, CurrentDampsTheRate) {
  const Physics ph(Params{});
  const ResistorInput u{false, 100.0};
  const double a0 = ph.derivatives(0.0, {-0.3, 0.0}, u).rate_rad_s;
  const double a1 = ph.derivatives(0.0, {-0.3, 1e-3}, u).rate_rad_s;
  const double kd = 3.0 * std::pow(ph.derived().field_T, 2) * 5000.0 * 5000.0 /
                    (4.0 * ph.derived().mass_kg * (100.0 + ph.derived().res_i_ohm));
  EXPECT_NEAR((a1 - a0) / 1e-3, -kd, 1e-6 * kd);
}

Params elliptic(double e) {
  Params p;
  p.orbit.eccentricity = e;
  return p;
}

TEST(KeplerOrbit, PerigeeAndApogeeRadiiAndAngles) {
  const Physics ph(elliptic(0.1));
  const double a = 7671e3;
  const double T = 2.0 * kPi / ph.derived().omega_rad_s;
  const OrbitState o0 = ph.orbit(0.0);
  EXPECT_NEAR(o0.r_m, a * 0.9, 1e-6);
  EXPECT_NEAR(o0.theta1_rad, 0.0, 1e-12);
  EXPECT_NEAR(o0.r_dot_m_s, 0.0, 1e-9);
  const OrbitState oh = ph.orbit(T / 2.0);
  EXPECT_NEAR(oh.r_m, a * 1.1, 1e-5);
  EXPECT_NEAR(oh.theta1_rad, kPi, 1e-9);
  const OrbitState o2 = ph.orbit(2.0 * T + 10.0);
  EXPECT_NEAR(o2.theta1_rad - ph.orbit(10.0).theta1_rad, 4.0 * kPi, 1e-8);  // continuous
  EXPECT_NEAR(o2.r_m, ph.orbit(10.0).r_m, 1e-5);
}

TEST(KeplerOrbit, AnalyticRatesMatchFiniteDifferences) {
  const Physics ph(elliptic(0.3));
  const double h = 0.5;
  for (double t : {100.0, 1500.0, 2900.0, 4400.0, 6100.0}) {
    const OrbitState o = ph.orbit(t);
    const OrbitState om = ph.orbit(t - h);
    const OrbitState op = ph.orbit(t + h);
    // central differences: error ~ h^2 x(3) / 6, relative ~1e-7 here
    const double vscale = 2.5e3;   // |rdot| up to e v ~ 2.5 km/s
    const double ascale = 3.0;     // |rddot| up to ~ GM e / r^2
    const double wscale = 2e-3;    // theta1dot
    const double wdscale = 2e-6;   // theta1ddot
    EXPECT_NEAR(o.r_dot_m_s, (op.r_m - om.r_m) / (2 * h), 1e-6 * vscale);
    EXPECT_NEAR(o.r_ddot_m_s2, (op.r_dot_m_s - om.r_dot_m_s) / (2 * h), 1e-6 * ascale);
    EXPECT_NEAR(o.theta1_dot_rad_s, (op.theta1_rad - om.theta1_rad) / (2 * h), 1e-6 * wscale);
    EXPECT_NEAR(o.theta1_ddot_rad_s2, (op.theta1_dot_rad_s - om.theta1_dot_rad_s) / (2 * h),
                1e-6 * wdscale);
  }
}

TEST(KeplerOrbit, ConservesAngularMomentumAndEnergyAndFieldFollowsInverseCube) {
  const Params p = elliptic(0.2);
  const Physics ph(p);
  const double gm = p.orbit.gm_m3_s2;
  const double a = p.orbit.radius_m;
  const double h0 = std::sqrt(gm * a * (1 - 0.04));
  const double k = p.field.mu0_over_4pi_T_m_A * p.field.dipole_moment_A_m2;
  for (double t = 0.0; t < 20000.0; t += 777.0) {
    const OrbitState o = ph.orbit(t);
    EXPECT_NEAR(o.r_m * o.r_m * o.theta1_dot_rad_s, h0, 1e-9 * h0);
    const double v2 = o.r_dot_m_s * o.r_dot_m_s + std::pow(o.r_m * o.theta1_dot_rad_s, 2);
    EXPECT_NEAR(v2, gm * (2.0 / o.r_m - 1.0 / a), 1e-9 * v2);  // vis-viva
    EXPECT_NEAR(o.r_ddot_m_s2 - o.r_m * o.theta1_dot_rad_s * o.theta1_dot_rad_s,
                -gm / (o.r_m * o.r_m), 1e-9);
    EXPECT_NEAR(o.field_T * std::pow(o.r_m, 3), k, 1e-9 * k);
  }
}

TEST(KeplerOrbit, VanishingEccentricityMatchesCircularTrajectory) {
  const Physics circ(Params{});
  const Physics ell(elliptic(1e-10));
  ASSERT_FALSE(ell.circular());
  TetherState a{deg_to_rad(-60.0), 0.0};
  TetherState b = a;
  const ResistorInput u{false, 300.0};
  for (int i = 0; i < 86400 / 5; ++i) {
    const double t = 5.0 * i;
    a = rk4_step(circ, t, a, u, 5.0);
    b = rk4_step(ell, t, b, u, 5.0);
  }
  EXPECT_GT(std::abs(a.theta_rad - deg_to_rad(-60.0)), 1e-3);  // it moved
  EXPECT_NEAR(a.theta_rad, b.theta_rad, 1e-6);
  EXPECT_NEAR(a.rate_rad_s, b.rate_rad_s, 1e-9);
}

TEST(KeplerOrbit, EccentricityDrivesLibrationFromRest) {
  // On an ellipse the radial vertical is not an equilibrium in open circuit: theta1ddot forces it.
  const Physics ell(elliptic(0.05));
  TetherState x{0.0, 0.0};
  for (int i = 0; i < 3000; ++i) x = rk4_step(ell, 1.0 * i + 600.0, x, ResistorInput{true, 0}, 1.0);
  EXPECT_GT(std::abs(x.theta_rad), 1e-3);
}

TEST(Rk4Step, IsFourthOrderAccurate) {
  const Physics ph(Params{});
  const ResistorInput u{false, 545.8};
  auto run = [&](double dt) {
    TetherState x{deg_to_rad(-30.0), 0.0};
    const int n = static_cast<int>(std::lround(6000.0 / dt));
    for (int i = 0; i < n; ++i) x = rk4_step(ph, i * dt, x, u, dt);
    return x.theta_rad;
  };
  const double ref = run(0.25);
  const double e10 = std::abs(run(10.0) - ref);
  const double e5 = std::abs(run(5.0) - ref);
  ASSERT_GT(e5, 0.0);
  EXPECT_GT(e10 / e5, 14.0);  // 2^4 = 16 (16.7 measured)
  EXPECT_LT(e10 / e5, 18.0);
}

}  // namespace
}  // namespace tether

namespace tether {
namespace {

// rk4_step forms stage sin/cos by the addition theorem; it must equal a plain RK4 on Eq. 9.
TEST(Rk4Step, EqualsPlainRk4OnDerivatives) {
  for (double e : {0.0, 0.1}) {
    Params p;
    p.orbit.eccentricity = e;
    const Physics ph(p);
    const ResistorInput u{false, 300.0};
    for (double dt : {1.0, 30.0, 400.0}) {  // 400 s: stage angles beyond the 0.01 rad window
      TetherState a{deg_to_rad(-50.0), 8e-4};
      for (int i = 0; i < 50; ++i) {  // step by step from the same state
        const double t = 100.0 + dt * i;
        TetherState b = a;
        a = rk4_step(ph, t, a, u, dt);
        auto f = [&](double tt, const TetherState& x) { return ph.derivatives(tt, x, u); };
        const TetherState k1 = f(t, b);
        const TetherState k2 = f(t + dt / 2, {b.theta_rad + dt / 2 * k1.theta_rad,
                                              b.rate_rad_s + dt / 2 * k1.rate_rad_s});
        const TetherState k3 = f(t + dt / 2, {b.theta_rad + dt / 2 * k2.theta_rad,
                                              b.rate_rad_s + dt / 2 * k2.rate_rad_s});
        const TetherState k4 =
            f(t + dt, {b.theta_rad + dt * k3.theta_rad, b.rate_rad_s + dt * k3.rate_rad_s});
        b = {b.theta_rad + dt / 6 * (k1.theta_rad + 2 * k2.theta_rad + 2 * k3.theta_rad + k4.theta_rad),
             b.rate_rad_s + dt / 6 * (k1.rate_rad_s + 2 * k2.rate_rad_s + 2 * k3.rate_rad_s + k4.rate_rad_s)};
        ASSERT_NEAR(a.theta_rad, b.theta_rad, 1e-13) << "e=" << e << " dt=" << dt << " i=" << i;
        ASSERT_NEAR(a.rate_rad_s, b.rate_rad_s, 1e-16) << "e=" << e << " dt=" << dt << " i=" << i;
      }
    }
  }
}

}  // namespace
}  // namespace tether

#include <array>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>

namespace tether {
namespace {

// rk4_step is Boost.Odeint's runge_kutta4 written out: bit for bit the same as runge_kutta4 on
// the same right-hand side (stage sin/cos by the addition theorem within 0.01 rad of the last
// exact evaluation, derivatives_conductance_sc), on the circle, on an ellipse, in open circuit.
TetherState odeint_rk4_reference(const Physics& ph, double t_s, const TetherState& x,
                                 const ResistorInput& u, double dt_s) {
  using State = std::array<double, 2>;
  boost::numeric::odeint::runge_kutta4<State> stepper;
  State y{x.theta_rad, x.rate_rad_s};
  const double g = u.open_circuit ? 0.0 : 1.0 / (u.res_u_ohm + ph.derived().res_i_ohm);
  double th_ref = x.theta_rad, s_ref = std::sin(th_ref), c_ref = std::cos(th_ref);
  auto rhs = [&](const State& st, State& dsdt, double t) {
    double s, c;
    sincos_from_reference(st[0], th_ref, s_ref, c_ref, s, c);
    const TetherState k = ph.derivatives_conductance_sc(t, TetherState{st[0], st[1]}, s, c, g);
    dsdt[0] = k.theta_rad;
    dsdt[1] = k.rate_rad_s;
  };
  stepper.do_step(rhs, y, t_s, dt_s);
  return TetherState{y[0], y[1]};
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

TEST(Rk4Step, IsOdeintRungeKutta4BitForBit) {
  long compared = 0;
  for (double e : {0.0, 0.01, 0.1}) {
    for (uint32_t tip : {0u, 1u}) {
      Params p;
      p.orbit.eccentricity = e;
      p.field.corotating_plasma = tip;
      p.tether.tip_mass_kg = 2.0 * tip;
      const Physics ph(p);
      for (const ResistorInput u : {ResistorInput{false, 545.8}, ResistorInput{false, 0.0},
                                    ResistorInput{true, 0.0}}) {
        for (double dt : {0.25, 1.0, 30.0, 400.0}) {
          TetherState a{deg_to_rad(-82.6), 3e-4};
          for (int i = 0; i < 400; ++i) {
            const double t = 17.0 + dt * i;
            const TetherState want = odeint_rk4_reference(ph, t, a, u, dt);
            const TetherState got = rk4_step(ph, t, a, u, dt);
            ASSERT_TRUE(same_bits(got.theta_rad, want.theta_rad) &&
                        same_bits(got.rate_rad_s, want.rate_rad_s))
                << "e=" << e << " tip=" << tip << " dt=" << dt << " i=" << i << " theta "
                << got.theta_rad << " vs " << want.theta_rad;
            a = got;
            ++compared;
          }
        }
      }
    }
  }
  EXPECT_EQ(compared, 3 * 2 * 3 * 4 * 400);
}

}  // namespace
}  // namespace tether
