// The estimator's electrodynamic torque scale k_ed (firmware/estimator.hpp, "Torque scale"):
// consistency over seeded runs (NEES of five states) on a maneuver, where the current varies and
// k_ed and Res_i are told apart, and at a hold, where only k_ed G is observable; convergence from
// a wrong k_ed; the Fig. 6 maneuver on a truth whose ED torque is 15 % stronger than the model's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <boost/math/distributions/chi_squared.hpp>

#include "common/control.hpp"
#include "firmware/estimator.hpp"
#include "tests/firmware/estimator_loop.hpp"
#include "tests/firmware/seeded_truth.hpp"

namespace tether::fw {
namespace {

using testing::fig6_params;
using testing::LoopConfig;
using testing::LoopRecord;
using testing::run_loop;
using testing::seeded_truth_params;
using testing::SeededNoise;
using testing::SeededTruth;

// The truth's dipole moment scaled so that k = (M/M0)^2 = k_ed.
Params fig6_with_torque_scale(double k_ed, bool estimate) {
  Params p = fig6_params();
  p.field.dipole_moment_A_m2 *= std::sqrt(k_ed);
  p.estimator.torque_scale = estimate ? 1 : 0;
  return p;
}

struct NeesResult {
  double nees_mean = 0.0;
  int nees_out = 0;
  double nis_mean = 0.0;
  int steps = 0;
  int gated = 0;
  double lo = 0.0, hi = 0.0;
  // Run means at the end: 1-sigma of k_ed, of ln(k_ed G) (dk/k - dRes_i/(Res_u + Res_i), what a
  // hold measures) and of the split dk/k + dRes_i/(Res_u + Res_i) (what it does not).
  double sigma_k_end = 0.0, sigma_kg_end = 0.0, sigma_split_end = 0.0;
};

// Seeded runs of the filter's own process model with the torque scale (conductance k_ed / (Res_u
// + Res_i), noise w ~ N(0, Q h) on all five states, the sensor v ~ N(0, R), the initial error from
// P0): the run-averaged NEES per step against chi2(5 R)/R. hold = true: the target is the start
// (constant Res_u); false: the Fig. 6 maneuver under the law on the true state.
NeesResult seeded_nees(bool hold, int runs, int steps) {
  const Params p = seeded_truth_params(true);
  const EstimatorParams& e = p.estimator;
  const Physics ph = model_physics(p);
  const double res_i0 = ph.derived().res_i_ohm;
  const double from = deg_to_rad(-82.82);
  const double target = hold ? from : deg_to_rad(-14.08);
  const ControlGains g = ControlGains::from(1.0, 1.7e-4);
  std::vector<double> nees_sum(steps, 0.0), nis_sum(steps, 0.0);
  std::vector<int> nis_n(steps, 0);
  NeesResult out;
  for (int run = 0; run < runs; ++run) {
    SeededNoise n01(5000 + run + (hold ? 100000 : 0));
    const EstimatorState x0{from, 0.0, 0.0, res_i0, 1.0};
    SeededTruth tr = SeededTruth::draw(e, from, res_i0, n01);
    Estimator est(ph, e, 0.0, x0);
    ResistorInput u = plant::equilibrium_input(ph, from);
    for (int k = 0; k < steps; ++k) {
      const double t = k;
      const UpdateResult ur = est.update(tr.sample(e, n01));
      if (ur.status == UpdateStatus::Gated) ++out.gated;
      nis_sum[k] += ur.test.nis;
      ++nis_n[k];
      const EstimatorState s = est.state();
      Estimator::Vec5 err;
      err << wrap_angle_rad(s.theta_rad - tr.theta), s.rate_rad_s - tr.rate, s.bias_rad - tr.bias,
          s.res_i_ohm - tr.res_i, s.torque_scale - tr.k_ed;
      const Estimator::Mat5 P = est.covariance5();
      nees_sum[k] += err.dot(P.ldlt().solve(err));
      if (!hold || k == 0) u = control_law(ph, t, tr.state(), target, g).command;
      if (k == steps - 1) {
        const double r_tot = u.res_u_ohm + s.res_i_ohm;
        Estimator::Vec5 a_obs = Estimator::Vec5::Zero(), a_split = Estimator::Vec5::Zero();
        a_obs(4) = 1.0 / s.torque_scale;  // d ln(k G) = dk/k - dRes_i/(Res_u + Res_i)
        a_obs(3) = -1.0 / r_tot;
        a_split(4) = 1.0 / s.torque_scale;  // the orthogonal-ish split dk/k + dRes_i/(...)
        a_split(3) = 1.0 / r_tot;
        out.sigma_k_end += est.sigma_torque_scale() / runs;
        out.sigma_kg_end += std::sqrt(a_obs.dot(P * a_obs)) / runs;
        out.sigma_split_end += std::sqrt(a_split.dot(P * a_split)) / runs;
      }
      tr.step(ph, e, res_i0, t, u, n01);
      EXPECT_TRUE(est.predict(1.0, u));
    }
    EXPECT_FALSE(est.diverged());
  }
  const boost::math::chi_squared nees_dist(5.0 * runs);
  out.lo = boost::math::quantile(nees_dist, 0.005) / runs;
  out.hi = boost::math::quantile(nees_dist, 0.995) / runs;
  out.steps = steps;
  for (int k = 0; k < steps; ++k) {
    const double a = nees_sum[k] / runs;
    out.nees_out += (a < out.lo || a > out.hi);
    out.nees_mean += a / steps;
    out.nis_mean += nis_sum[k] / nis_n[k] / steps;
  }
  return out;
}

TEST(EstimatorTorqueScaleConsistency, FiveStateNeesStaysInsideItsChiSquareBoundsOnTheManeuver) {
  const NeesResult r = seeded_nees(false, 40, 3 * 3600);
  std::printf("maneuver: NEES mean %.3f (5 dof), %d of %d steps outside [%.2f, %.2f]; NIS mean %.3f; "
              "gated %d; end sigma(k_ed) %.2e, sigma(ln k_ed G) %.2e, sigma(split) %.2e\n",
              r.nees_mean, r.nees_out, r.steps, r.lo, r.hi, r.nis_mean, r.gated, r.sigma_k_end,
              r.sigma_kg_end, r.sigma_split_end);
  EXPECT_NEAR(r.nees_mean, 5.0, 0.5);
  EXPECT_NEAR(r.nis_mean, 2.0, 0.2);
  EXPECT_LT(r.nees_out, r.steps * 5 / 100);
  EXPECT_LT(r.gated, 40 * r.steps / 1000);
  // k_ed learned: its 1-sigma well below the 0.05 it started with.
  EXPECT_LT(r.sigma_k_end, 0.3 * 0.05);
}

TEST(EstimatorTorqueScaleConsistency, AtAHoldOnlyKTimesGIsLearnedAndTheSplitKeepsItsPrior) {
  const NeesResult r = seeded_nees(true, 40, 3 * 3600);
  const NeesResult m = seeded_nees(false, 40, 3 * 3600);
  std::printf("hold: NEES mean %.3f (5 dof), %d of %d steps outside [%.2f, %.2f]; NIS mean %.3f; "
              "gated %d; end sigma(k_ed) %.2e, sigma(ln k_ed G) %.2e, sigma(split) %.2e "
              "(maneuver: %.2e)\n",
              r.nees_mean, r.nees_out, r.steps, r.lo, r.hi, r.nis_mean, r.gated, r.sigma_k_end,
              r.sigma_kg_end, r.sigma_split_end, m.sigma_split_end);
  EXPECT_NEAR(r.nees_mean, 5.0, 0.5) << "consistent where only the product is observable";
  EXPECT_LT(r.nees_out, r.steps * 5 / 100);
  // The product is measured, the split is not: its 1-sigma keeps about half of the prior's
  // (0.05 and 2 ohm / 162 ohm: 0.051; the hold law on the noisy truth still moves Res_u a
  // little), far above the product's, and above the maneuver's, where the current varies.
  EXPECT_LT(r.sigma_kg_end, 0.2 * r.sigma_split_end);
  EXPECT_GT(r.sigma_split_end, 0.02);
  EXPECT_LT(m.sigma_split_end, 0.85 * r.sigma_split_end);
}

TEST(EstimatorTorqueScaleConvergence, FromAWrongKEdTheEstimateConvergesDuringTheManeuver) {
  // The truth is the model (k = 1); the filter starts at k_ed = 0.8.
  LoopConfig cfg;
  cfg.p = fig6_with_torque_scale(1.0, true);
  cfg.duration_s = 8 * 3600.0;
  cfg.law_on_estimate = false;
  cfg.have_x0 = true;
  cfg.x0 = EstimatorState{deg_to_rad(-82.82), 0.0, 0.0, model_physics(cfg.p).derived().res_i_ohm, 0.8};
  const LoopRecord r = run_loop(cfg);
  ASSERT_FALSE(r.diverged);
  double t1 = 0.0;
  int outside = 0;
  for (size_t i = 0; i < r.t_s.size(); ++i) {
    if (!(std::fabs(r.k_hat[i] - 1.0) <= 0.01)) t1 = r.t_s[i];
    outside += std::fabs(r.k_hat[i] - 1.0) > 3.0 * r.sigma_k[i] + 1e-9;
  }
  std::printf("k_ed from 0.8: within 1 %% of the truth after %.0f s, final %.5f +- %.5f; outside "
              "3 sigma in %d of %zu samples\n",
              t1, r.k_hat.back(), r.sigma_k.back(), outside, r.t_s.size());
  EXPECT_LT(t1, 6 * 3600.0);
  EXPECT_NEAR(r.k_hat.back(), 1.0, 0.003);
  EXPECT_LT(outside, static_cast<int>(r.t_s.size() / 100)) << "the sigma it reports holds";
}

TEST(EstimatorTorqueScaleClosedLoop, ATruthWithK115SettlesWithinATenthOfADegreeAndFailedBefore) {
  const double target = -14.08;
  LoopConfig on;
  on.p = fig6_with_torque_scale(1.15, true);
  on.correct_res_i = true;  // the controller's default (estimator.law_res_i = 1)
  LoopConfig off = on;
  off.p.estimator.torque_scale = 0;
  const LoopRecord a = run_loop(on);
  const LoopRecord b = run_loop(off);
  ASSERT_FALSE(a.diverged);
  double t1 = 0.0;
  for (size_t i = 0; i < a.t_s.size(); ++i) {
    if (!(std::fabs(a.k_hat[i] - 1.15) <= 0.0115)) t1 = a.t_s[i];
  }
  const double err_on = std::fabs(rad_to_deg(a.theta_true.back()) - target);
  const double err_off = std::fabs(rad_to_deg(b.theta_true.back()) - target);
  std::printf("k = 1.15: with k_ed final error %.5f deg, settled %.2f h, k_ed within 1 %% after "
              "%.0f s, final %.5f +- %.5f, Res_i %.3f ohm; without: final error %.3f deg\n",
              err_on, a.settle_s / 3600.0, t1, a.k_hat.back(), a.sigma_k.back(),
              a.res_i_hat.back(), err_off);
  EXPECT_LT(err_on, 0.1);
  EXPECT_LT(a.settle_s, 25 * 3600.0 - 3600.0);
  EXPECT_NEAR(a.k_hat.back(), 1.15, 0.005);
  EXPECT_GT(err_off, 0.1) << "the four-state filter cannot absorb k = 1.15 (Res_i would go < 0)";
  EXPECT_EQ(a.fdi.isolations, 0u);
}

// Five dispersed truths of examples/mc/fig6_truth_10pct.toml (runs 78, 926, 676, 558, 681 of
// its 1,000: the two smallest and two largest k = (M/M0)^2 / ((rho/rho0)(A/A0)) and the median),
// each with its length, resistivity, density, area and dipole moment: the controller's law with
// k_ed ends within 0.1 deg; k_ed and Res_i are checked against the truth's k and Res_i
// (measured: k_ed within 0.02 %, Res_i within 0.08 ohm, k_ed within 1 % of its final value after
// 1.2-1.7 h).
TEST(EstimatorTorqueScaleClosedLoop, DispersedTruthsOfTheTenPercentCampaignSettleAndKEdIsLearned) {
  struct Truth {
    int run;
    double length_m, resistivity_ohm_m, density_kg_m3, area_m2, dipole_A_m2;
  };
  const Truth truths[] = {
      {78, 5518.685421897768, 3.270928950937537e-08, 2960.1423079843003, 3.56052267659996e-06, 5.912388863339869e+22},
      {926, 5433.971449624806, 2.9695420583869694e-08, 2832.5728449414496, 3.3816630618383e-06, 5.680109058703389e+22},
      {676, 4635.7040488753355, 2.535929136148081e-08, 2741.3715839932997, 2.917967089348045e-06, 7.614657837100671e+22},
      {558, 5492.738603799805, 3.018453343936729e-08, 2438.6210357408213, 2.570274054680517e-06, 9.447642711545607e+22},
      {681, 4680.3234891958755, 3.101192775497188e-08, 2419.96225019157, 2.5195877861510115e-06, 1.0046488850627843e+23},
  };
  for (const Truth& tr : truths) {
    LoopConfig cfg;
    cfg.p = fig6_params();
    cfg.p.estimator.torque_scale = 1;
    cfg.correct_res_i = true;
    const Params nominal = cfg.p;
    cfg.p.tether.length_m = tr.length_m;
    cfg.p.tether.resistivity_ohm_m = tr.resistivity_ohm_m;
    cfg.p.tether.density_kg_m3 = tr.density_kg_m3;
    cfg.p.tether.area_m2 = tr.area_m2;
    cfg.p.field.dipole_moment_A_m2 = tr.dipole_A_m2;
    const double m = tr.dipole_A_m2 / nominal.field.dipole_moment_A_m2;
    const double k = m * m / ((tr.density_kg_m3 / nominal.tether.density_kg_m3) *
                              (tr.area_m2 / nominal.tether.area_m2));
    const double res_i = truth_physics(cfg.p).derived().res_i_ohm;
    const LoopRecord r = run_loop(cfg);
    ASSERT_FALSE(r.diverged) << tr.run;
    double t_k = 0.0;  // last time k_ed was more than 1 % from its final value
    for (size_t i = 0; i < r.t_s.size(); ++i) {
      if (!(std::fabs(r.k_hat[i] / r.k_hat.back() - 1.0) <= 0.01)) t_k = r.t_s[i];
    }
    const double err = std::fabs(rad_to_deg(r.theta_true.back()) + 14.08);
    std::printf("run %d: k %.4f, k_ed %.4f +- %.4f (%.2f %% off), within 1 %% of its final value "
                "after %.2f h; Res_i %.3f ohm, estimate %.3f; settled %.2f h, final error %.5f deg\n",
                tr.run, k, r.k_hat.back(), r.sigma_k.back(), 100.0 * (r.k_hat.back() / k - 1.0),
                t_k / 3600.0, res_i, r.res_i_hat.back(), r.settle_s / 3600.0, err);
    EXPECT_LT(err, 0.1) << tr.run;
    EXPECT_LT(r.settle_s, 20 * 3600.0) << tr.run;
    EXPECT_NEAR(r.k_hat.back() / k, 1.0, 0.01) << tr.run;
    EXPECT_NEAR(r.res_i_hat.back(), res_i, 0.5) << tr.run;
    EXPECT_LT(t_k, 6 * 3600.0) << tr.run;
  }
}

// Why the torque scale is not the default (docs/faults.md): in a blind prediction (no samples,
// the plant frozen with its last setpoint, 10000-13000 s of the Fig. 6 maneuver on the nominal
// truth) sigma(theta2) starts higher with k_ed and grows, and passes the FDI's coast bound
// (estimator.fdi_coast_sigma_theta_rad, 0.05 deg) after ~1000 s; without it never does (measured,
// 1 s cycles: 0.047 -> 0.065 deg against 0.021 -> 0.019 deg).
TEST(EstimatorTorqueScaleCoast, SigmaThetaGrowsFasterInABlindPredictionWithKEd) {
  const auto run = [](bool ks) {
    LoopConfig cfg;
    cfg.p = fig6_with_torque_scale(1.0, ks);
    cfg.correct_res_i = true;
    cfg.use_fdi = false;
    cfg.duration_s = 13000.0;
    cfg.freeze_from_s = 10000.0;
    cfg.freeze_to_s = 13000.0;
    return run_loop(cfg);
  };
  const LoopRecord a = run(false), b = run(true);
  const double bound = fig6_params().estimator.fdi_coast_sigma_theta_rad;
  const auto first_above = [&](const LoopRecord& r) {
    for (size_t i = 10000; i < r.t_s.size(); ++i) {
      if (r.sigma_theta[i] > bound) return r.t_s[i] - 10000.0;
    }
    return -1.0;
  };
  std::printf("blind 3000 s from 10000 s: sigma(theta2) at start %.4f / %.4f deg, after 1000 s "
              "%.4f / %.4f, after 3000 s %.4f / %.4f (4 / 5 states); coast bound passed after "
              "%.0f / %.0f s (-1: never)\n",
              rad_to_deg(a.sigma_theta[10000]), rad_to_deg(b.sigma_theta[10000]),
              rad_to_deg(a.sigma_theta[11000]), rad_to_deg(b.sigma_theta[11000]),
              rad_to_deg(a.sigma_theta.back()), rad_to_deg(b.sigma_theta.back()), first_above(a),
              first_above(b));
  EXPECT_GT(b.sigma_theta.back(), 1.5 * a.sigma_theta.back());
}

}  // namespace
}  // namespace tether::fw
