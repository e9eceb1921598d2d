// Eq. 11 roots, their stability, the inverse, Eq. 12, against the reference values (the paper
// and an independent re-implementation).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "common/equilibria.hpp"

namespace tether {
namespace {

struct Expected {
  double theta_deg;
  bool stable;
};

void expect_roots(double res_u, const std::vector<Expected>& want, double tol_deg) {
  const Physics ph(Params{});
  const std::vector<Equilibrium> got = equilibria(ph, res_u);
  ASSERT_EQ(got.size(), want.size()) << "Res_u = " << res_u;
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_NEAR(rad_to_deg(got[i].theta_rad), want[i].theta_deg, tol_deg) << "Res_u = " << res_u;
    EXPECT_EQ(got[i].stable, want[i].stable) << "Res_u = " << res_u << " root " << i;
    EXPECT_EQ(got[i].stability, want[i].stable ? Stability::Stable : Stability::Unstable);
  }
}

// Independent column, tolerance 0.02 deg except 0.3 deg near the fold (101.2 Ohm).
TEST(EquilibriaIndependent, At545p8Ohm) {
  expect_roots(545.8, {{-165.940, true}, {-89.994, false}, {-14.070, true}, {90.004, false}}, 0.02);
}
TEST(EquilibriaIndependent, At101p2Ohm) {
  expect_roots(101.2, {{-99.200, true}, {-88.217, false}, {-82.592, true}, {90.009, false}}, 0.3);
}
TEST(EquilibriaIndependent, At0Ohm) { expect_roots(0.0, {{-90.027, true}, {90.014, false}}, 0.02); }
TEST(EquilibriaIndependent, At200Ohm) {
  expect_roots(200.0, {{-144.003, true}, {-89.973, false}, {-36.031, true}, {90.007, false}}, 0.02);
}
TEST(EquilibriaIndependent, At1000Ohm) {
  expect_roots(1000.0, {{-172.114, true}, {-89.997, false}, {-7.891, true}, {90.002, false}}, 0.02);
}

// Paper column: -165.93 and -14.08 stable at 545.8 Ohm; -82.82 at 101.2 Ohm (0.3 deg: fold).
TEST(EquilibriaPaper, At545p8OhmStableAtMinus165p93AndMinus14p08) {
  const Physics ph(Params{});
  const auto eq = equilibria(ph, 545.8);
  ASSERT_EQ(eq.size(), 4u);
  EXPECT_NEAR(rad_to_deg(eq[0].theta_rad), -165.93, 0.02);
  EXPECT_NEAR(rad_to_deg(eq[2].theta_rad), -14.08, 0.02);
  EXPECT_TRUE(eq[0].stable);
  EXPECT_TRUE(eq[2].stable);
}
TEST(EquilibriaPaper, At101p2OhmMinus82p82) {
  const Physics ph(Params{});
  const auto eq = equilibria(ph, 101.2);
  ASSERT_EQ(eq.size(), 4u);
  EXPECT_NEAR(rad_to_deg(eq[2].theta_rad), -82.82, 0.3);
  EXPECT_TRUE(eq[2].stable);
}

TEST(EquilibriaEigenvalues, StableRootsAreWeaklyDampedFociSaddlesHaveAPositiveRealRoot) {
  const Physics ph(Params{});
  const Derived& d = ph.derived();
  const double res = 545.8 + d.res_i_ohm;
  const double kd = 3.0 * d.field_T * d.field_T * 5000.0 * 5000.0 / (4.0 * d.mass_kg * res);
  for (const Equilibrium& e : equilibria(ph, 545.8)) {
    const auto& ev = e.eigenvalues;
    // trace of the Jacobian = -k_d, whatever the root
    EXPECT_NEAR(ev[0].real() + ev[1].real(), -kd, 1e-6 * kd);
    if (e.stable) {
      EXPECT_NEAR(ev[0].real(), -kd / 2.0, 1e-6 * kd);
      EXPECT_GT(std::abs(ev[0].imag()), 1e-4);  // oscillatory, period ~ 1 h
    } else {
      EXPECT_GT(std::max(ev[0].real(), ev[1].real()), 1e-4);
      EXPECT_EQ(ev[0].imag(), 0.0);
    }
  }
}

TEST(EquilibriaEigenvalues, OpenCircuitGivesUndampedCentresAndSaddles) {
  const Physics ph(Params{});
  const auto eq = equilibria(ph, std::numeric_limits<double>::infinity());
  ASSERT_EQ(eq.size(), 4u);  // 0, 180 (centres), +-90 (saddles)
  int marginal = 0;
  int unstable = 0;
  for (const Equilibrium& e : eq) {
    if (e.stability == Stability::Marginal) ++marginal;
    if (e.stability == Stability::Unstable) ++unstable;
    EXPECT_FALSE(e.stable);
  }
  EXPECT_EQ(marginal, 2);
  EXPECT_EQ(unstable, 2);
  EXPECT_NEAR(rad_to_deg(eq[1].theta_rad), 0.0, 1e-9);
  EXPECT_NEAR(rad_to_deg(eq[3].theta_rad), 180.0, 1e-9);
}

double g_of(const Physics& ph, double res_u, double th) {
  const double c = ph.derived().critical_res_ohm / (res_u + ph.derived().res_i_ohm);
  return std::sin(th) * std::cos(th) + c * (std::cos(th) + 5000.0 / (2.0 * 7671e3));
}

// Brute force: sign changes of g on a fine grid (misses nothing but near-tangent pairs).
int grid_root_count(const Physics& ph, double res_u) {
  const int n = 200000;
  int count = 0;
  double prev = g_of(ph, res_u, -std::numbers::pi);
  for (int i = 1; i <= n; ++i) {
    const double cur = g_of(ph, res_u, -std::numbers::pi + 2.0 * std::numbers::pi * i / n);
    if ((cur < 0.0) != (prev < 0.0)) ++count;
    prev = cur;
  }
  return count;
}

// A stable focus's real part is -k_d/2 ~ 1/Res: at large Res it is below any fixed tolerance,
// but trace < 0 < determinant still holds.
TEST(EquilibriaStability, TheRootNearZeroStaysStableAtLargeResistance) {
  const Physics ph(Params{});
  for (double res_u : {65000.0, 67000.0, 1e5}) {
    const auto eq = equilibria(ph, res_u);
    ASSERT_EQ(eq.size(), 4u) << res_u;
    EXPECT_NEAR(rad_to_deg(eq[2].theta_rad), -0.12 * 67043.6 / (res_u + 43.6), 0.01) << res_u;
    EXPECT_EQ(eq[2].stability, Stability::Stable) << res_u;
    EXPECT_TRUE(eq[2].stable) << res_u;
    EXPECT_EQ(eq[0].stability, Stability::Stable) << res_u;
    EXPECT_EQ(eq[1].stability, Stability::Unstable) << res_u;
    EXPECT_EQ(eq[3].stability, Stability::Unstable) << res_u;
  }
  const ResistanceResult r = equilibrium_resistance(ph, deg_to_rad(-0.11));
  EXPECT_TRUE(r.feasible) << r.reason;
  EXPECT_TRUE(r.stable);
}

TEST(EquilibriaStability, TraceAndDeterminantDecide) {
  const Physics ph(Params{});
  const Linearization focus = linearize(ph, deg_to_rad(-14.07), 545.8 + 43.6085);
  EXPECT_LT(focus.jacobian[3], 0.0);  // trace
  EXPECT_LT(focus.jacobian[2], 0.0);  // det = -a > 0
  EXPECT_EQ(focus.stability, Stability::Stable);
  const Linearization saddle = linearize(ph, deg_to_rad(-90.0), 545.8 + 43.6085);
  EXPECT_EQ(saddle.stability, Stability::Unstable);
  const Linearization centre =
      linearize(ph, 0.0, std::numeric_limits<double>::infinity());
  EXPECT_EQ(centre.stability, Stability::Marginal);
}

TEST(EquilibriaRoots, AgreeWithFineGridSignChangesAcrossResistances) {
  const Physics ph(Params{});
  for (double res_u : {0.0, 10.0, 50.0, 90.0, 99.0, 102.0, 110.0, 143.0, 300.0, 3000.0, 1e5}) {
    const auto eq = equilibria(ph, res_u);
    EXPECT_EQ(static_cast<int>(eq.size()), grid_root_count(ph, res_u)) << res_u;
    for (const Equilibrium& e : eq) {
      EXPECT_LT(std::abs(g_of(ph, res_u, e.theta_rad)), 1e-14) << res_u;
      EXPECT_GT(e.theta_rad, -std::numbers::pi);
      EXPECT_LE(e.theta_rad, std::numbers::pi);
    }
  }
}

// Near the fold two roots merge; a grid would miss the pair, the extremum-bracketing does not.
TEST(EquilibriaRoots, FindsBothRootsJustAboveTheFold) {
  const Physics ph(Params{});
  double lo = 99.0;   // 2 roots
  double hi = 101.2;  // 4 roots
  ASSERT_EQ(equilibria(ph, lo).size(), 2u);
  ASSERT_EQ(equilibria(ph, hi).size(), 4u);
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (equilibria(ph, mid).size() >= 3 ? hi : lo) = mid;
  }
  // the fold lies close to (and below) 101.2 Ohm
  EXPECT_GT(hi, 99.5);
  EXPECT_LT(hi, 101.2);
  const auto just_above = equilibria(ph, hi + 1e-6);
  ASSERT_EQ(just_above.size(), 4u);
  const double gap = just_above[2].theta_rad - just_above[1].theta_rad;
  EXPECT_GT(gap, 0.0);
  EXPECT_LT(gap, deg_to_rad(0.5));  // a near-tangent pair
  EXPECT_NE(just_above[1].stable, just_above[2].stable);  // a saddle and a focus
  EXPECT_EQ(equilibria(ph, lo - 1e-6).size(), 2u);
}

TEST(EquilibriaRoots, RejectNonPhysicalResistance) {
  const Physics ph(Params{});
  EXPECT_THROW(equilibria(ph, -100.0), std::invalid_argument);
  EXPECT_THROW(equilibria(ph, std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
}

// Inverse: independent column to 0.01 Ohm (0.1 Ohm for 2009.1).
TEST(EquilibriumResistance, MatchesIndependentInverseValues) {
  const Physics ph(Params{});
  struct Row {
    double theta_deg, res_u, tol;
  };
  for (const Row& r : {Row{-14.08, 545.38, 0.01}, Row{-165.93, 545.39, 0.01},
                       Row{-82.82, 101.14, 0.01}, Row{-100.0, 101.57, 0.01},
                       Row{-176.0, 2009.1, 0.1}}) {
    const ResistanceResult res = equilibrium_resistance(ph, deg_to_rad(r.theta_deg));
    EXPECT_TRUE(res.feasible) << r.theta_deg << ": " << res.reason;
    EXPECT_TRUE(res.reason.empty());
    EXPECT_TRUE(res.stable) << r.theta_deg;
    EXPECT_NEAR(res.res_u_ohm, r.res_u, r.tol) << r.theta_deg;
  }
}

TEST(EquilibriumResistance, MatchesPaperPairsWithinATenthOfAPercent) {
  const Physics ph(Params{});
  EXPECT_NEAR(equilibrium_resistance(ph, deg_to_rad(-14.08)).res_u_ohm, 545.8, 0.001 * 545.8);
  EXPECT_NEAR(equilibrium_resistance(ph, deg_to_rad(-165.93)).res_u_ohm, 545.8, 0.001 * 545.8);
  EXPECT_NEAR(equilibrium_resistance(ph, deg_to_rad(-82.82)).res_u_ohm, 101.2, 0.001 * 101.2);
}

TEST(EquilibriumResistance, RoundTripsThroughTheRootFinder) {
  const Physics ph(Params{});
  for (double deg = -179.0; deg < 0.0; deg += 3.7) {
    const ResistanceResult r = equilibrium_resistance(ph, deg_to_rad(deg));
    if (!r.feasible) continue;
    bool found = false;
    for (const Equilibrium& e : equilibria(ph, r.res_u_ohm)) {
      if (std::abs(rad_to_deg(e.theta_rad) - deg) < 1e-7) found = true;
    }
    EXPECT_TRUE(found) << deg;
  }
}

TEST(EquilibriumResistance, InfeasibleNearZeroNinetyAndOneEighty) {
  const Physics ph(Params{});
  for (double deg : {0.0, 90.0, -90.0, 180.0, -180.0}) {
    const ResistanceResult r = equilibrium_resistance(ph, deg_to_rad(deg));
    EXPECT_FALSE(r.feasible) << deg;
    EXPECT_NE(r.reason.find("no finite resistance"), std::string::npos) << r.reason;
    EXPECT_EQ(r.reason.find('\n'), std::string::npos);
  }
}

TEST(EquilibriumResistance, InfeasibleWhereItWouldNeedNegativeResistance) {
  const Physics ph(Params{});
  // between -90 deg and the zero of cos(th) + L/2r at -90.0187 deg, and in (0, 90) and (90, 180)
  for (double deg : {10.0, 45.0, 120.0, 170.0, -90.01}) {
    const ResistanceResult r = equilibrium_resistance(ph, deg_to_rad(deg));
    EXPECT_FALSE(r.feasible) << deg;
    EXPECT_NE(r.reason.find("negative"), std::string::npos) << deg << ": " << r.reason;
  }
  // -90.022 deg (between -90.0187 and the Res_u = 0 root at -90.027) needs a total below Res_i
  const ResistanceResult r = equilibrium_resistance(ph, deg_to_rad(-90.022));
  EXPECT_FALSE(r.feasible);
  EXPECT_LT(r.res_u_ohm, 0.0);
  EXPECT_NE(r.reason.find("< 0"), std::string::npos) << r.reason;
}

TEST(EquilibriumResistance, InfeasibleAboveActuatorMaximum) {
  Params p;
  p.actuator.res_u_max_ohm = 1000.0;
  const Physics ph(p);
  const ResistanceResult r = equilibrium_resistance(ph, deg_to_rad(-176.0));
  EXPECT_FALSE(r.feasible);
  EXPECT_NEAR(r.res_u_ohm, 2009.1, 0.1);
  EXPECT_NE(r.reason.find("maximum"), std::string::npos);
  EXPECT_FALSE(equilibrium_resistance(ph, std::numeric_limits<double>::quiet_NaN()).feasible);
}

TEST(Eq12, ApproximationsLieCloseToExactRoots) {
  const Physics ph(Params{});
  for (double res_u : {200.0, 545.8, 1000.0}) {
    const Eq12Approx a = eq12_approx(ph, res_u);
    ASSERT_TRUE(a.above_critical);
    const auto eq = equilibria(ph, res_u);
    ASSERT_EQ(eq.size(), 4u);
    EXPECT_NEAR(eq[0].theta_rad, a.sin_branch_rad[0], deg_to_rad(0.1)) << res_u;
    EXPECT_NEAR(eq[1].theta_rad, a.cos_branch_rad[0], deg_to_rad(0.1)) << res_u;
    EXPECT_NEAR(eq[2].theta_rad, a.sin_branch_rad[1], deg_to_rad(0.1)) << res_u;
    EXPECT_NEAR(eq[3].theta_rad, a.cos_branch_rad[1], deg_to_rad(0.1)) << res_u;
  }
  const Eq12Approx below = eq12_approx(ph, 50.0);
  EXPECT_FALSE(below.above_critical);
  EXPECT_TRUE(std::isnan(below.sin_branch_rad[0]));
  EXPECT_NEAR(rad_to_deg(below.cos_branch_rad[1]), 90.0187, 1e-3);
  EXPECT_NEAR(below.critical_res_ohm, 143.238, 1e-3);
}

}  // namespace
}  // namespace tether
