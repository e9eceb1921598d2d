// The truth plant's ladder of effects (common/physics.hpp): each is inert when off (the paper's
// physics bit for bit) and agrees with a derivation that does not share the implementation's
// algebra (Cartesian emf integral, Newtonian torque of exact gravity, equilibrium scaling laws).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>

#include "common/equilibria.hpp"
#include "common/physics.hpp"

namespace tether {
namespace {

using Vec = std::array<double, 2>;
double dot(const Vec& a, const Vec& b) { return a[0] * b[0] + a[1] * b[1]; }

Params with_plasma() {
  Params p;
  p.field.corotating_plasma = 1;
  return p;
}

Params with_tip(double m_kg) {
  Params p;
  p.tether.tip_mass_kg = m_kg;
  return p;
}

// Every way Physics is used gives the same bits as the paper's physics.
void expect_bit_identical(const Physics& a, const Physics& b) {
  for (double th = -3.1; th < 3.2; th += 0.37) {
    for (double rate : {-1e-3, 0.0, 2e-4}) {
      const TetherState x{th, rate};
      for (const ResistorInput& u :
           {ResistorInput{false, 545.8}, ResistorInput{false, 0.0}, ResistorInput{true, 0.0}}) {
        for (double t : {0.0, 1234.5}) {
          EXPECT_EQ(a.derivatives(t, x, u).rate_rad_s, b.derivatives(t, x, u).rate_rad_s);
          EXPECT_EQ(a.electrical(t, x, u).emf_V, b.electrical(t, x, u).emf_V);
          EXPECT_EQ(a.force_N(t, x, u), b.force_N(t, x, u));
          const TetherState ya = rk4_step(a, t, x, u, 1.0);
          const TetherState yb = rk4_step(b, t, x, u, 1.0);
          EXPECT_EQ(ya.theta_rad, yb.theta_rad);
          EXPECT_EQ(ya.rate_rad_s, yb.rate_rad_s);
        }
      }
    }
  }
  EXPECT_EQ(a.inertia_kg_m2(), b.inertia_kg_m2());
}

TEST(TruthEffects, DefaultsListNoEffectAndEachSwitchIsNamed) {
  Params p;
  EXPECT_TRUE(truth_effects(p).empty());
  p.orbit.eccentricity = 0.01;
  p.field.corotating_plasma = 1;
  p.tether.tip_mass_kg = 10.0;
  const auto e = truth_effects(p);
  ASSERT_EQ(e.size(), 3u);
  EXPECT_EQ(e[0], "elliptic_orbit");
  EXPECT_EQ(e[1], "corotating_plasma");
  EXPECT_EQ(e[2], "tip_mass");
}

TEST(TruthEffects, ModelPhysicsNeverHasTheEffects) {
  Params p = with_plasma();
  p.tether.tip_mass_kg = 50.0;
  const Physics model = model_physics(p);
  EXPECT_TRUE(truth_effects(model.params()).empty());
  expect_bit_identical(model, Physics(Params{}));
}

// ---------------------------------------------------------------- effect 2: corotating plasma

TEST(CorotatingPlasma, InertWhenOffWhateverTheEarthRate) {
  Params p;
  p.field.earth_rotation_rad_s = 9e-5;  // the rate alone switches nothing
  expect_bit_identical(Physics(p), Physics(Params{}));
  p.orbit.eccentricity = 0.05;
  Params q;
  q.orbit.eccentricity = 0.05;
  expect_bit_identical(Physics(p), Physics(q));
}

TEST(CorotatingPlasma, LowersTheEmfAtRestByOmegaEOverOmegaAbout8Percent) {
  const Physics paper{Params{}};
  const Physics truth{with_plasma()};
  const double k = 1.0 - 7.2921150e-5 / paper.derived().omega_rad_s;
  EXPECT_NEAR(k, 0.9224, 1e-4);  // the "about 8 %"
  for (double deg : {-165.93, -82.82, -14.08, 30.0}) {
    const TetherState x{deg_to_rad(deg), 0.0};
    const ResistorInput u{false, 545.8};
    EXPECT_NEAR(truth.electrical(0.0, x, u).emf_V, k * paper.electrical(0.0, x, u).emf_V,
                1e-12 * std::abs(paper.electrical(0.0, x, u).emf_V));
    EXPECT_NEAR(truth.force_N(0.0, x, u), k * paper.force_N(0.0, x, u),
                1e-12 * std::abs(paper.force_N(0.0, x, u)));
  }
}

// Independent: the motional emf in the plasma's frame, integral of ((v - w_E z x R) x B) . b ds
// along the tether, with R, v in inertial Cartesian coordinates (B = B z uniform along L, as the
// paper assumes), on an ellipse and with the tether swinging.
TEST(CorotatingPlasma, EmfEqualsCartesianIntegralInThePlasmaFrame) {
  Params p = with_plasma();
  p.orbit.eccentricity = 0.05;
  const Physics ph(p);
  const double L = p.tether.length_m;
  const double wE = p.field.earth_rotation_rad_s;
  for (double t : {0.0, 1000.0, 4321.0}) {
    const OrbitState o = ph.orbit(t);
    for (double th : {-2.5, -0.3, 1.0}) {
      const double rate = 3e-4;
      const double phi = o.theta1_rad + th;
      const Vec er{std::cos(o.theta1_rad), std::sin(o.theta1_rad)};
      const Vec et{-er[1], er[0]};
      const Vec b{std::cos(phi), std::sin(phi)};
      const Vec bperp{-b[1], b[0]};
      const Vec vp{o.r_dot_m_s * er[0] + o.r_m * o.theta1_dot_rad_s * et[0],
                   o.r_dot_m_s * er[1] + o.r_m * o.theta1_dot_rad_s * et[1]};
      const double phidot = o.theta1_dot_rad_s + rate;
      double emf = 0.0;
      const int n = 400;  // midpoint rule; the integrand is linear in s, so this is exact
      for (int i = 0; i < n; ++i) {
        const double s = (i + 0.5) * L / n;
        const Vec R{o.r_m * er[0] + s * b[0], o.r_m * er[1] + s * b[1]};
        const Vec v{vp[0] + s * phidot * bperp[0], vp[1] + s * phidot * bperp[1]};
        const Vec vrel{v[0] + wE * R[1], v[1] - wE * R[0]};  // v - wE z x R
        const Vec vxB{vrel[1] * o.field_T, -vrel[0] * o.field_T};  // (vx, vy, 0) x (0, 0, B)
        emf += dot(vxB, b) * L / n;
      }
      const double got = ph.electrical(t, TetherState{th, rate}, ResistorInput{false, 545.8}).emf_V;
      EXPECT_NEAR(got, emf, 1e-9 * std::abs(emf) + 1e-9) << "t " << t << " theta " << th;
    }
  }
}

// Independent: at rest on a circle the ED term scales by k = 1 - w_E/w, so an equilibrium of the
// paper's Eq. 11 at total resistance Res is one of the corotating truth at k Res.
TEST(CorotatingPlasma, MovesTheEquilibriaAsAScaledResistance) {
  const Physics paper{Params{}};
  const Physics truth{with_plasma()};
  const double res_i = paper.derived().res_i_ohm;
  const double k = 1.0 - truth.params().field.earth_rotation_rad_s / paper.derived().omega_rad_s;
  const double w2 = paper.derived().omega_rad_s * paper.derived().omega_rad_s;
  for (double res_u : {545.8, 1000.0, 200.0}) {
    const double res_paper_u = (res_u + res_i) / k - res_i;
    for (const Equilibrium& eq : equilibria(paper, res_paper_u)) {
      const double acc =
          truth.derivatives(0.0, TetherState{eq.theta_rad, 0.0}, ResistorInput{false, res_u})
              .rate_rad_s;
      EXPECT_NEAR(acc, 0.0, 1e-12 * w2) << res_u << " " << eq.theta_rad;
    }
    // ... and the paper's equilibrium at res_u is not one of the truth's.
    const auto eqs = equilibria(paper, res_u);
    const double acc =
        truth.derivatives(0.0, TetherState{eqs.back().theta_rad, 0.0}, ResistorInput{false, res_u})
            .rate_rad_s;
    EXPECT_GT(std::abs(acc), 1e-6 * w2);
  }
  // The resistance the target -14.08 deg needs drops from 545.4 to k (545.4 + Res_i) - Res_i.
  const double need = equilibrium_resistance(paper, deg_to_rad(-14.08)).res_u_ohm;
  const double need_truth = k * (need + res_i) - res_i;
  EXPECT_NEAR(need_truth, 499.6, 0.5);
  EXPECT_NEAR(truth.derivatives(0.0, TetherState{deg_to_rad(-14.08), 0.0},
                                ResistorInput{false, need_truth})
                  .rate_rad_s,
              0.0, 1e-12 * w2);
}

// ---------------------------------------------------------------- effect 7: tip mass

TEST(TipMass, InertWhenZero) {
  expect_bit_identical(Physics(with_tip(0.0)), Physics(Params{}));
  EXPECT_EQ(derive(with_tip(0.0)).lc_m, 2500.0);
}

TEST(TipMass, MovesTheCentreOfMassAndAddsInertia) {
  const Params p = with_tip(42.4115);  // about the tether's own mass
  const Derived d = derive(p);
  EXPECT_NEAR(d.lc_m, (d.mass_kg * 2500.0 + 42.4115 * 5000.0) / (d.mass_kg + 42.4115), 1e-9);
  EXPECT_NEAR(d.lc_m, 3750.0, 0.1);
  const Physics ph(p);
  EXPECT_NEAR(ph.inertia_kg_m2(), d.mass_kg * 25e6 / 3.0 + 42.4115 * 25e6, 1e-6);
}

// Independent: a rigid body pinned on a circular orbit librates at sqrt(3) omega whatever its
// mass distribution (theta2ddot = -3 w^2 sin cos in open circuit).
TEST(TipMass, OpenCircuitLibrationIsIndependentOfTheMassDistribution) {
  const Physics paper{Params{}};
  const double w = paper.derived().omega_rad_s;
  for (double m : {1.0, 42.0, 1000.0}) {
    const Physics ph(with_tip(m));
    for (double th = -3.0; th < 3.1; th += 0.25) {
      const TetherState x{th, 1e-4};
      const double acc = ph.derivatives(0.0, x, ResistorInput{true, 0.0}).rate_rad_s;
      EXPECT_NEAR(acc, -3.0 * w * w * std::sin(th) * std::cos(th), 1e-9 * w * w) << m << " " << th;
    }
  }
}

// Independent: with current the ED term is divided by I / I_0, so the paper's equilibrium at Res
// holds with the tip mass at Res I_0 / I.
TEST(TipMass, EquilibriaScaleWithTheInertia) {
  const Physics paper{Params{}};
  const Physics ph(with_tip(20.0));
  const double ratio = ph.inertia_kg_m2() / paper.inertia_kg_m2();
  const double res_i = paper.derived().res_i_ohm;
  const double w2 = paper.derived().omega_rad_s * paper.derived().omega_rad_s;
  for (double res_u : {545.8, 1000.0}) {
    for (const Equilibrium& eq : equilibria(paper, (res_u + res_i) * ratio - res_i)) {
      EXPECT_NEAR(ph.derivatives(0.0, TetherState{eq.theta_rad, 0.0}, ResistorInput{false, res_u})
                      .rate_rad_s,
                  0.0, 1e-12 * w2);
    }
  }
}

// Independent: Newton about the accelerating pin, I phi_ddot = int s b_perp . (g(R) - a_pin) dm
// with the EXACT inverse-square gravity of every tether element and the tip mass (no expansion),
// phi = theta1 + theta2, a_pin the Kepler acceleration -GM R_pin / r^3. Eq. 9's gravity is the
// second-order expansion, so the two agree to O(L/r) of the gravity-gradient term.
TEST(TipMass, MatchesNewtonianTorqueOfExactGravityOnAnEllipse) {
  for (double m_tip : {0.0, 30.0}) {
    Params p = with_tip(m_tip);
    p.orbit.eccentricity = 0.05;
    const Physics ph(p);
    const double L = p.tether.length_m;
    const double gm = p.orbit.gm_m3_s2;
    const double m_c = ph.derived().mass_kg;
    for (double t : {0.0, 1500.0, 3700.0}) {
      const OrbitState o = ph.orbit(t);
      const double w2 = o.theta1_dot_rad_s * o.theta1_dot_rad_s;
      for (double th : {-2.4, -1.0, -0.25, 0.7, 2.0}) {
        const double phi = o.theta1_rad + th;
        const Vec Rp{o.r_m * std::cos(o.theta1_rad), o.r_m * std::sin(o.theta1_rad)};
        const double r3 = o.r_m * o.r_m * o.r_m;
        const Vec ap{-gm * Rp[0] / r3, -gm * Rp[1] / r3};
        const Vec b{std::cos(phi), std::sin(phi)};
        const Vec bperp{-b[1], b[0]};
        auto torque_per_mass = [&](double s) {
          const Vec R{Rp[0] + s * b[0], Rp[1] + s * b[1]};
          const double d = std::hypot(R[0], R[1]);
          const Vec g{-gm * R[0] / (d * d * d), -gm * R[1] / (d * d * d)};
          return s * dot(bperp, Vec{g[0] - ap[0], g[1] - ap[1]});
        };
        double torque = 0.0;
        const int n = 2000;
        for (int i = 0; i < n; ++i) {  // Simpson-free midpoint: error O(n^-2) of a smooth integrand
          torque += torque_per_mass((i + 0.5) * L / n) * m_c / n;
        }
        torque += torque_per_mass(L) * m_tip;
        const double phi_ddot = torque / ph.inertia_kg_m2();
        const double expected = phi_ddot - o.theta1_ddot_rad_s2;
        const double got =
            ph.derivatives(t, TetherState{th, 2e-4}, ResistorInput{true, 0.0}).rate_rad_s;
        EXPECT_NEAR(got, expected, 3e-3 * w2) << m_tip << " t " << t << " theta " << th;
      }
    }
  }
}

// ---------------------------------------------------------------- equilibria of the truth

// Eq. 11 and its linearization for a truth with effects (ed_rest_scale, ed_rate_scale) agree
// with the full Eq. 9 dynamics: every root is a rest point of Physics::derivatives and the
// Jacobian equals a central finite difference of it.
TEST(TruthEquilibria, RootsAndJacobianMatchTheTruthDynamics) {
  for (const Params& p : {with_plasma(), with_tip(25.0), [] {
         Params q = with_plasma();
         q.tether.tip_mass_kg = 10.0;
         return q;
       }()}) {
    const Physics ph(p);
    EXPECT_NE(ph.ed_rest_scale(), 1.0);
    const double w2 = ph.derived().omega_rad_s * ph.derived().omega_rad_s;
    for (double res_u : {545.8, 200.0, 1000.0}) {
      const ResistorInput u{false, res_u};
      const auto eqs = equilibria(ph, res_u);
      ASSERT_EQ(eqs.size(), 4u);
      for (const Equilibrium& eq : eqs) {
        EXPECT_NEAR(ph.derivatives(0.0, TetherState{eq.theta_rad, 0.0}, u).rate_rad_s, 0.0,
                    1e-12 * w2);
        const Linearization lin = linearize(ph, eq.theta_rad, res_u + ph.derived().res_i_ohm);
        const double h = 1e-6;
        const double da =
            (ph.derivatives(0.0, TetherState{eq.theta_rad + h, 0.0}, u).rate_rad_s -
             ph.derivatives(0.0, TetherState{eq.theta_rad - h, 0.0}, u).rate_rad_s) / (2 * h);
        const double hr = 1e-7;
        const double dr = (ph.derivatives(0.0, TetherState{eq.theta_rad, hr}, u).rate_rad_s -
                           ph.derivatives(0.0, TetherState{eq.theta_rad, -hr}, u).rate_rad_s) /
                          (2 * hr);
        EXPECT_NEAR(lin.jacobian[2], da, 1e-6 * w2);
        EXPECT_NEAR(lin.jacobian[3], dr, 1e-6 * std::abs(dr));
      }
      // The inverse gives back the resistance at the stable root near -14 deg (or its branch).
      const ResistanceResult rr = equilibrium_resistance(ph, eqs[2].theta_rad);
      EXPECT_NEAR(rr.res_u_ohm, res_u, 1e-6 * res_u);
    }
  }
}

}  // namespace
}  // namespace tether
