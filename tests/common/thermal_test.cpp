// Truth-plant effects 4 (tether temperature) and 6 (resistor-bank heat), common/thermal.hpp:
// inert when off (the paper's path bit for bit), and checked against closed forms computed here
// from the raw parameters (radiative balance, small-signal time constant, shadow geometry,
// the bank's linear ODE and its derating curve).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "common/control.hpp"
#include "common/equilibria.hpp"
#include "common/simulate.hpp"
#include "common/thermal.hpp"

namespace tether {
namespace {

constexpr double kSigma = 5.670374419e-8;

Params thermal_on() {
  Params p;
  p.tether.thermal = 1;
  return p;
}

// d L of the paper's tether from the raw parameters (A = pi mm^2: d = 2 mm).
double dl_m2(const Params& p) {
  return 2.0 * std::sqrt(p.tether.area_m2 / std::numbers::pi) * p.tether.length_m;
}

// Integrates the tether's dT/dt alone with a frozen environment and Joule power joule(T).
template <class Joule>
double integrate_T(const Thermal& th, const SunView& v, double T, double seconds, Joule joule) {
  const double h = 5.0;
  for (double t = 0; t < seconds; t += h) {
    auto f = [&](double x) { return th.tether_dT_dt(v, x, joule(x)); };
    const double k1 = f(T), k2 = f(T + 0.5 * h * k1), k3 = f(T + 0.5 * h * k2), k4 = f(T + h * k3);
    T += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return T;
}

TEST(Thermal, OffKeepsTheFixedResistanceAndThePapersStepBitForBit) {
  Params p;
  p.tether.emissivity = 0.9;  // thermal constants changed, switch off: nothing may move
  p.tether.initial_temp_K = 400.0;
  p.actuator.bank_rated_power_W = 1.0;
  const Physics ph(p);
  const Thermal th(p);
  EXPECT_FALSE(th.any_on());
  for (double T : {100.0, 293.15, 500.0}) EXPECT_EQ(th.res_i_ohm(T), ph.derived().res_i_ohm);
  for (double theta : {-1.4, -0.25, 0.3}) {
    for (const ResistorInput& u : {ResistorInput{false, 545.8}, ResistorInput{true, 0.0}}) {
      const TruthState s{TetherState{theta, 1e-4}, th.initial()};
      const TetherState a = rk4_step(ph, 100.0, s.x, u, 1.0);
      const TruthState b = truth_rk4_step(ph, th, 100.0, s, u, 1.0);
      EXPECT_EQ(a.theta_rad, b.x.theta_rad);
      EXPECT_EQ(a.rate_rad_s, b.x.rate_rad_s);
      EXPECT_EQ(b.th.tether_K, 400.0);
      EXPECT_EQ(truth_electrical(ph, th, 100.0, s, u).current_A,
                ph.electrical(100.0, s.x, u).current_A);
      const BankInput bi = bank_input(ph, th, 100.0, s, u);
      EXPECT_FALSE(bi.derated);
      EXPECT_EQ(bi.applied.res_u_ohm, u.res_u_ohm);
    }
  }
  const ControlGains g = ControlGains::from(1.0, 1.7e-4);
  const ManeuverResult r0 = simulate_maneuver(Physics(Params{}), deg_to_rad(-82.82),
                                              deg_to_rad(-14.08), g, 3600.0, 1.0, {});
  const ManeuverResult r1 = simulate_maneuver(ph, deg_to_rad(-82.82), deg_to_rad(-14.08), g,
                                              3600.0, 1.0, {});
  EXPECT_EQ(r0.final_theta_rad, r1.final_theta_rad);
  EXPECT_EQ(r0.max_res_u_unclamped_ohm, r1.max_res_u_unclamped_ohm);
  EXPECT_EQ(r1.min_res_i_ohm, ph.derived().res_i_ohm);
  EXPECT_EQ(r1.max_res_i_ohm, ph.derived().res_i_ohm);
  EXPECT_TRUE(truth_effects(p).empty());
}

TEST(Thermal, ResistanceFollowsTheLinearAluminiumLaw) {
  const Params p = thermal_on();
  const Thermal th(p);
  const double r0 = p.tether.resistivity_ohm_m * p.tether.length_m / p.tether.area_m2;
  EXPECT_DOUBLE_EQ(th.res_i_ohm(293.15), r0);
  EXPECT_NEAR(th.res_i_ohm(393.15) / r0, 1.39, 1e-12);  // 0.39 %/K over 100 K
  EXPECT_NEAR(th.res_i_ohm(193.15) / r0, 0.61, 1e-12);
}

TEST(Thermal, SteadyStateInSunAndEclipseIsTheRadiativeBalance) {
  const Params p = thermal_on();
  const Thermal th(p);
  const double dl = dl_m2(p);
  const double F = std::pow(p.orbit.earth_radius_m / p.orbit.radius_m, 2);
  const double a_s = p.tether.absorptivity, eps = p.tether.emissivity;
  const double S = p.orbit.solar_constant_W_m2;
  // Sub-solar point: sun, albedo at cos z = 1, Earth IR; eclipse: Earth IR only.
  const double q_sun = a_s * S * dl + a_s * p.orbit.albedo * S * dl * F + eps * p.orbit.earth_ir_W_m2 * dl * F;
  const double q_ecl = eps * p.orbit.earth_ir_W_m2 * dl * F;
  const double k = eps * kSigma * std::numbers::pi * dl;
  const double T_sun = std::pow(q_sun / k, 0.25);
  const double T_ecl = std::pow(q_ecl / k, 0.25);
  const auto none = [](double) { return 0.0; };
  const double got_sun = integrate_T(th, SunView{1.0, 1.0, F}, 293.15, 2e5, none);
  const double got_ecl = integrate_T(th, SunView{0.0, -1.0, F}, 293.15, 4e5, none);
  std::printf("steady tether temperature: sun %.2f K, eclipse %.2f K\n", got_sun, got_ecl);
  EXPECT_NEAR(got_sun, T_sun, 1e-6 * T_sun);
  EXPECT_NEAR(got_ecl, T_ecl, 1e-6 * T_ecl);
  EXPECT_GT(T_sun, 350.0);
  EXPECT_LT(T_ecl, 200.0);
  // With a fixed current the Joule term I^2 Res_i(T) joins the balance: bisection here.
  const double I = 1.0;
  auto balance = [&](double T) {
    return q_sun + I * I * th.res_i_ohm(T) - k * T * T * T * T;
  };
  double lo = 100, hi = 1000;
  for (int i = 0; i < 200; ++i) (balance(0.5 * (lo + hi)) > 0 ? lo : hi) = 0.5 * (lo + hi);
  const double got_joule =
      integrate_T(th, SunView{1.0, 1.0, F}, 293.15, 2e5, [&](double T) { return I * I * th.res_i_ohm(T); });
  EXPECT_NEAR(got_joule, lo, 1e-6 * lo);
  EXPECT_GT(got_joule, got_sun);
}

TEST(Thermal, RelaxationTimeConstantIsHeatCapacityOverRadiativeConductance) {
  const Params p = thermal_on();
  const Thermal th(p);
  const double dl = dl_m2(p);
  const double m_c = p.tether.density_kg_m3 * p.tether.area_m2 * p.tether.length_m;
  const double F = std::pow(p.orbit.earth_radius_m / p.orbit.radius_m, 2);
  const SunView v{1.0, 0.0, F};
  const auto none = [](double) { return 0.0; };
  const double T_ss = integrate_T(th, v, 293.15, 3e5, none);
  const double tau = m_c * p.tether.specific_heat_J_kg_K /
                     (4.0 * p.tether.emissivity * kSigma * std::numbers::pi * dl * std::pow(T_ss, 3));
  const double dT0 = 0.5;
  const double after = integrate_T(th, v, T_ss + dT0, std::round(tau / 5.0) * 5.0, none);
  std::printf("tau = %.0f s at T = %.1f K; decay over tau %.4f (exp(-1) = %.4f)\n", tau, T_ss,
              (after - T_ss) / dT0, std::exp(-1.0));
  EXPECT_NEAR((after - T_ss) / dT0, std::exp(-1.0), 0.01);
  EXPECT_GT(tau, 1000.0);
}

TEST(Thermal, EclipseFractionOfTheEquatorialOrbitIsTheCylindricalShadow) {
  for (double dec : {0.0, 20.0}) {
    Params p = thermal_on();
    p.orbit.sun_declination_deg = dec;
    p.orbit.sun_longitude_deg = 40.0;
    const Physics ph(p);
    const Thermal th(p);
    const int n = 100000;
    int dark = 0;
    double t_mid = 0;
    for (int i = 0; i < n; ++i) {
      const double t = ph.derived().orbit_period_s * i / n;
      if (th.sun_view(ph.orbit(t)).sunlit == 0.0) {
        ++dark;
        t_mid += t;
      }
    }
    // Shadow when cos(dec) cos(theta1 - lon) < -sqrt(1 - (R/r)^2): half-width acos of that.
    const double c = std::sqrt(1.0 - std::pow(p.orbit.earth_radius_m / p.orbit.radius_m, 2)) /
                     std::cos(deg_to_rad(dec));
    const double want = c < 1.0 ? std::acos(c) / std::numbers::pi : 0.0;
    EXPECT_NEAR(static_cast<double>(dark) / n, want, 2e-4) << dec;
    // The shadow is centred opposite the sun.
    const double mid_deg = rad_to_deg(ph.derived().omega_rad_s * t_mid / dark);
    EXPECT_NEAR(mid_deg, 220.0, 0.1);
  }
}

TEST(Thermal, ResistanceSwingsTensOfPercentOverAnOrbit) {
  Params p = thermal_on();
  Physics ph(p);
  const Thermal th(p);
  TruthState s{TetherState{deg_to_rad(-14.07), 0.0}, th.initial()};
  const ResistorInput u{false, 545.8};
  const double period = ph.derived().orbit_period_s;
  double t = 0;
  const double h = 1.0;
  double lo = 1e9, hi = 0, tlo = 1e9, thi = 0;
  while (t < 6.0 * period) {
    s = truth_rk4_step(ph, th, t, s, u, h);
    t += h;
    if (t > 5.0 * period) {
      const double r = th.res_i_ohm(s.th.tether_K);
      lo = std::min(lo, r);
      hi = std::max(hi, r);
      tlo = std::min(tlo, s.th.tether_K);
      thi = std::max(thi, s.th.tether_K);
    }
  }
  std::printf("orbit 6: tether %.1f .. %.1f K, Res_i %.2f .. %.2f Ohm (swing %.1f %% of %.2f)\n",
              tlo, thi, lo, hi, 100.0 * (hi - lo) / ph.derived().res_i_ohm, ph.derived().res_i_ohm);
  EXPECT_GT((hi - lo) / ph.derived().res_i_ohm, 0.10);
  EXPECT_LT((hi - lo) / ph.derived().res_i_ohm, 1.0);
  // Eq. 9 sees Res_i(T): the state stays finite and theta2 near its equilibrium's band.
  EXPECT_TRUE(std::isfinite(s.x.theta_rad));
}

TEST(Thermal, CoupledDerivativeIsEq9AtTheHotResistancePlusTheHeatBalance) {
  Params p = thermal_on();
  const Physics ph(p);
  const Thermal th(p);
  const TruthState s{TetherState{-0.3, 1e-4}, ThermalState{350.0, 300.0}};
  const ResistorInput u{false, 545.8};
  const TruthState d = truth_derivatives(ph, th, 1000.0, s, u);
  Params q;  // the paper's physics with the resistivity of a 350 K tether
  q.tether.resistivity_ohm_m *= 1.0 + 0.0039 * (350.0 - 293.15);
  const Physics hot(q);
  const TetherState want = hot.derivatives(1000.0, s.x, u);
  EXPECT_NEAR(d.x.rate_rad_s, want.rate_rad_s, 1e-15 + 1e-12 * std::abs(want.rate_rad_s));
  const Electrical e = hot.electrical(1000.0, s.x, u);
  const SunView v = th.sun_view(ph.orbit(1000.0));
  const double joule = e.current_A * e.current_A * hot.derived().res_i_ohm;
  EXPECT_NEAR(d.th.tether_K, th.tether_dT_dt(v, 350.0, joule), 1e-15);
  EXPECT_EQ(d.th.bank_K, 0.0);
}

// truth_derivatives evaluates the orbit and sin/cos once per call; the result is bit for bit
// the three separate evaluations (Eq. 9, the open-circuit emf, the sun view at orbit(t)), on
// the circle, the ellipse, the offset dipole and with the OML current.
TEST(Thermal, CoupledDerivativeIsBitForBitTheSeparateEvaluations) {
  for (int variant = 0; variant < 4; ++variant) {
    Params p = thermal_on();
    if (variant == 1) p.orbit.eccentricity = 0.01;
    if (variant == 2) {
      p.field.tilted_dipole = 1;
      p.field.dipole_offset_x_m = 3e5;
      p.field.dipole_offset_y_m = -4e5;
    }
    if (variant == 3) p.field.oml = 1;
    const Physics ph(p);
    const Thermal th(p);
    for (const double t : {0.0, 1234.5, 40000.0}) {
      const TruthState s{TetherState{-0.3, 1e-4}, ThermalState{350.0, 300.0}};
      const ResistorInput u{false, 545.8};
      const TruthState d = truth_derivatives(ph, th, t, s, u);
      const double res_i = th.res_i_ohm(350.0);
      const double g = 1.0 / (545.8 + res_i);
      const TetherState want = ph.derivatives_conductance(t, s.x, g);
      const double emf = ph.electrical(t, s.x, ResistorInput{true, 0.0}).emf_V;
      const double i = emf * g;
      const double dT = th.tether_dT_dt(th.sun_view(ph.orbit(t)), 350.0, i * i * res_i);
      EXPECT_EQ(d.x.theta_rad, want.theta_rad) << variant << " " << t;
      EXPECT_EQ(d.x.rate_rad_s, want.rate_rad_s) << variant << " " << t;
      EXPECT_EQ(d.th.tether_K, dT) << variant << " " << t;
    }
  }
}

// truth_step is the plant's substep sequence: bank_input, truth_rk4_step, bank_after.
TEST(Thermal, TruthStepIsTheBankInputRk4AndBankUpdateSequence) {
  Params p = thermal_on();
  p.actuator.bank_thermal = 1;
  p.actuator.bank_initial_K = 400.0;  // derated: the bank raises the resistance
  const Physics ph(p);
  const Thermal th(p);
  TruthState s{TetherState{deg_to_rad(-14.08), 0.0}, th.initial()};
  bool derated = false;
  for (int i = 0; i < 200; ++i) {
    const double t = 10.0 * i;
    const ResistorInput u{false, i % 3 == 0 ? 100.0 : 545.8};
    const TruthStep got = truth_step(ph, th, t, s, u, 10.0);
    const BankInput b = bank_input(ph, th, t, s, u);
    TruthState want = truth_rk4_step(ph, th, t, s, b.applied, 10.0);
    want.th.bank_K = th.bank_after(want.th.bank_K, b.power_W, 10.0);
    ASSERT_EQ(got.s.x.theta_rad, want.x.theta_rad);
    ASSERT_EQ(got.s.x.rate_rad_s, want.x.rate_rad_s);
    ASSERT_EQ(got.s.th.tether_K, want.th.tether_K);
    ASSERT_EQ(got.s.th.bank_K, want.th.bank_K);
    ASSERT_EQ(got.bank.derated, b.derated);
    ASSERT_EQ(got.bank.power_W, b.power_W);
    derated = derated || b.derated;
    s = got.s;
  }
  EXPECT_TRUE(derated);
  // Both effects off: rk4_step on x, bit for bit.
  const Params q;
  const Physics pq(q);
  const Thermal tq(q);
  const TruthState s0{TetherState{-0.3, 1e-4}, tq.initial()};
  const TruthStep r = truth_step(pq, tq, 5.0, s0, ResistorInput{false, 545.8}, 1.0);
  const TetherState x = rk4_step(pq, 5.0, s0.x, ResistorInput{false, 545.8}, 1.0);
  EXPECT_EQ(r.s.x.theta_rad, x.theta_rad);
  EXPECT_EQ(r.s.x.rate_rad_s, x.rate_rad_s);
  EXPECT_EQ(r.s.th.tether_K, s0.th.tether_K);
}

TEST(BankHeat, PaperHoldDissipatesAboutSixHundredWatts) {
  // The paper's hold at Res_u = 545.8 Ohm: I = emf / (Res_u + Res_i), emf = B L (r w cos + L/2 w).
  const Params p;
  const Physics ph(p);
  double theta = 0;  // the root near -14.07 deg
  for (const Equilibrium& e : equilibria(ph, 545.8))
    if (std::abs(e.theta_rad + 0.2456) < std::abs(theta + 0.2456)) theta = e.theta_rad;
  ASSERT_NEAR(rad_to_deg(theta), -14.07, 0.01);
  const Derived d = derive(p);
  const double emf = d.field_T * p.tether.length_m *
                     (p.orbit.radius_m * d.omega_rad_s * std::cos(theta) +
                      0.5 * p.tether.length_m * d.omega_rad_s);
  const double i = emf / (545.8 + d.res_i_ohm);
  const Thermal th(p);
  const BankInput b = bank_input(ph, th, 0.0, TruthState{TetherState{theta, 0.0}, {}},
                                 ResistorInput{false, 545.8});
  std::printf("hold at %.3f deg: I = %.4f A, I^2 Res_u = %.1f W, I^2 (Res_u + Res_i) = %.1f W\n",
              rad_to_deg(theta), i, i * i * 545.8, i * i * (545.8 + d.res_i_ohm));
  EXPECT_NEAR(b.power_W, i * i * 545.8, 1e-9 * b.power_W);
  // The "about 620 W" is the whole circuit's I^2 (Res_u + Res_i); the bank's share is less.
  EXPECT_NEAR(i * i * (545.8 + d.res_i_ohm), 620.0, 10.0);
  EXPECT_NEAR(b.power_W, 575.0, 10.0);
}

TEST(BankHeat, LinearBankOdeAndTheDeratingCurve) {
  Params p;
  p.actuator.bank_thermal = 1;
  const Thermal th(p);
  const double C = p.actuator.bank_heat_capacity_J_K, G = p.actuator.bank_conductance_W_K;
  // Exact solution against many small Euler steps of C dT/dt = P - G (T - T_sink).
  double T = 293.15;
  for (int i = 0; i < 100000; ++i) T += 0.01 * (500.0 - G * (T - 293.15)) / C;
  EXPECT_NEAR(th.bank_after(293.15, 500.0, 1000.0), T, 1e-3);
  EXPECT_NEAR(th.bank_after(293.15, 500.0, 1e6), 293.15 + 500.0 / G, 1e-9);
  EXPECT_EQ(th.bank_allowed_W(300.0), p.actuator.bank_rated_power_W);
  EXPECT_NEAR(th.bank_allowed_W(0.5 * (p.actuator.bank_derate_start_K + p.actuator.bank_max_K)),
              0.5 * p.actuator.bank_rated_power_W, 1e-9);
  EXPECT_EQ(th.bank_allowed_W(p.actuator.bank_max_K + 1.0), 0.0);
  // The protection's resistance dissipates exactly the allowed power and lies above Res_i.
  const double emf = 600.0, ri = 43.6;
  for (double allowed : {100.0, 300.0, 500.0}) {
    const double r = Thermal::bank_limit_ohm(emf, ri, allowed, 200.0, 1e5);
    EXPECT_NEAR(emf * emf * r / ((r + ri) * (r + ri)), allowed, 1e-9 * allowed);
    EXPECT_GT(r, ri);
  }
  EXPECT_EQ(Thermal::bank_limit_ohm(emf, ri, 2000.0, 200.0, 1e5), 200.0);  // below the limit
  EXPECT_TRUE(std::isinf(Thermal::bank_limit_ohm(emf, ri, 0.0, 200.0, 1e5)));
  EXPECT_TRUE(std::isinf(Thermal::bank_limit_ohm(emf, ri, 1.0, 200.0, 1e4)));  // root > max
}

}  // namespace
}  // namespace tether
