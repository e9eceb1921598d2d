// The estimator (firmware/estimator.hpp): consistency (NEES and NIS within their chi-square
// bounds over seeded runs whose truth has exactly the process and measurement noise the filter
// assumes), convergence from a wrong initial state, observability of a sensor bias and of a
// wrong Res_i, NaN and missing samples, the guards; and the paper's law fed the estimate on the
// truth plant: the Fig. 6 maneuver still settles, and rides through a 50-minute dropout.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <utility>

#include <boost/math/distributions/chi_squared.hpp>

#include "common/control.hpp"
#include "common/equilibria.hpp"
#include "firmware/controller.hpp"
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
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Time (s) after which |series| stays below tol until the end; the end if it never does.
double settled_after(const LoopRecord& r, const std::vector<double>& err, double tol) {
  double last = 0.0;
  for (size_t i = 0; i < err.size(); ++i) {
    if (!(std::fabs(err[i]) <= tol)) last = r.t_s[i];
  }
  return last;
}

// ---------------------------------------------------------------- consistency (NEES / NIS)

TEST(EstimatorConsistency, MeanNeesAndNisStayInsideTheirChiSquareBoundsOverSeededRuns) {
  // The truth is the filter's own process model with its noise: Eq. 9 (RK4, 1 s) under the
  // Fig. 6 law on the true state, plus w ~ N(0, Q h) on all four states each step, the sensor
  // with v ~ N(0, R); the initial error drawn from P0. 40 runs of 3 h.
  // Process noise large enough to matter against the dynamics over the run.
  const Params p = seeded_truth_params(false);
  const EstimatorParams& e = p.estimator;
  const Physics ph = model_physics(p);
  const double res_i0 = ph.derived().res_i_ohm;
  const double target = deg_to_rad(-14.08);
  const ControlGains g = ControlGains::from(1.0, 1.7e-4);
  constexpr int kRuns = 40;
  constexpr int kSteps = 3 * 3600;
  std::vector<double> nees_sum(kSteps, 0.0), nis_sum(kSteps, 0.0);
  std::vector<int> nis_n(kSteps, 0);
  int gated = 0;
  for (int run = 0; run < kRuns; ++run) {
    SeededNoise n01(1000 + run);
    const double from = deg_to_rad(-82.82);
    const EstimatorState x0{from, 0.0, 0.0, res_i0};
    SeededTruth tr = SeededTruth::draw(e, from, res_i0, n01);
    Estimator est(ph, e, 0.0, x0);
    ResistorInput u = plant::equilibrium_input(ph, from);
    for (int k = 0; k < kSteps; ++k) {
      const double t = k;
      const UpdateResult ur = est.update(tr.sample(e, n01));
      if (ur.status == UpdateStatus::Gated) ++gated;
      nis_sum[k] += ur.test.nis;
      ++nis_n[k];
      const EstimatorState s = est.state();
      Estimator::Vec4 err(wrap_angle_rad(s.theta_rad - tr.theta), s.rate_rad_s - tr.rate,
                          s.bias_rad - tr.bias, s.res_i_ohm - tr.res_i);
      nees_sum[k] += err.dot(est.covariance().ldlt().solve(err));
      u = control_law(ph, t, tr.state(), target, g).command;
      // Truth step: the filter's process model (conductance 1/(Res_u + Res_i_true)) + noise.
      tr.step(ph, e, res_i0, t, u, n01);
      ASSERT_TRUE(est.predict(1.0, u));
    }
    ASSERT_FALSE(est.diverged());
  }
  // Per time step, the run-averaged NEES ~ chi2(4 R)/R: count the steps outside its 99 %
  // interval (expected 1 %), and the grand mean against 4.
  const boost::math::chi_squared nees_dist(4.0 * kRuns), nis_dist(2.0 * kRuns);
  const double lo4 = boost::math::quantile(nees_dist, 0.005) / kRuns;
  const double hi4 = boost::math::quantile(nees_dist, 0.995) / kRuns;
  const double lo2 = boost::math::quantile(nis_dist, 0.005) / kRuns;
  const double hi2 = boost::math::quantile(nis_dist, 0.995) / kRuns;
  int nees_out = 0, nis_out = 0;
  double nees_mean = 0.0, nis_mean = 0.0;
  for (int k = 0; k < kSteps; ++k) {
    const double a = nees_sum[k] / kRuns, b = nis_sum[k] / nis_n[k];
    nees_out += (a < lo4 || a > hi4);
    nis_out += (b < lo2 || b > hi2);
    nees_mean += a / kSteps;
    nis_mean += b / kSteps;
  }
  std::printf("NEES: mean %.3f (4 dof), %d of %d steps outside [%.2f, %.2f]; NIS: mean %.3f (2 dof), "
              "%d outside [%.2f, %.2f]; gated %d of %d samples\n",
              nees_mean, nees_out, kSteps, lo4, hi4, nis_mean, nis_out, lo2, hi2, gated,
              kRuns * kSteps);
  EXPECT_NEAR(nees_mean, 4.0, 0.4);
  EXPECT_NEAR(nis_mean, 2.0, 0.2);
  EXPECT_LT(nees_out, kSteps * 5 / 100) << "expected ~1 % of the steps outside the 99 % interval";
  EXPECT_LT(nis_out, kSteps * 5 / 100);
  EXPECT_LT(gated, kRuns * kSteps / 1000);
}

// ---------------------------------------------------------------- the truth plant runs

TEST(EstimatorConvergence, FromAWrongInitialStateTheEstimateConvergesDuringTheManeuver) {
  LoopConfig cfg;
  cfg.p = fig6_params();
  cfg.duration_s = 6 * 3600.0;
  cfg.law_on_estimate = false;
  cfg.have_x0 = true;
  // 1 deg and 2e-5 rad/s off, Res_i 5 ohm off (the truth is the model).
  cfg.x0 = EstimatorState{deg_to_rad(-82.82 + 1.0), 2e-5, 0.0,
                          model_physics(cfg.p).derived().res_i_ohm + 5.0};
  const LoopRecord r = run_loop(cfg);
  ASSERT_FALSE(r.diverged);
  const double t_theta1 = settled_after(r, r.theta_err, deg_to_rad(0.1));
  const double t_theta = settled_after(r, r.theta_err, deg_to_rad(0.01));
  std::vector<double> rate_err(r.t_s.size()), res_err(r.t_s.size());
  for (size_t i = 0; i < r.t_s.size(); ++i) {
    rate_err[i] = r.rate_hat[i] - r.rate_true[i];
    res_err[i] = r.res_i_hat[i] - model_physics(cfg.p).derived().res_i_ohm;
  }
  const double t_rate = settled_after(r, rate_err, 1e-7);
  const double t_res = settled_after(r, res_err, 0.5);
  int outside_3sigma = 0;
  for (size_t i = 0; i < r.t_s.size(); ++i) {
    outside_3sigma += std::fabs(r.theta_err[i]) > 3.0 * r.sigma_theta[i];
  }
  std::printf("wrong start: theta within 0.1 deg after %.0f s, within 0.01 deg after %.0f s, rate "
              "within 1e-7 rad/s after %.0f s, Res_i within 0.5 ohm after %.0f s; final Res_i "
              "error %.3f ohm; |theta error| > 3 sigma in %d of %zu samples\n",
              t_theta1, t_theta, t_rate, t_res, res_err.back(), outside_3sigma, r.t_s.size());
  EXPECT_LT(t_theta1, 3600.0);
  EXPECT_LT(t_theta, 5 * 3600.0);
  EXPECT_LT(outside_3sigma, static_cast<int>(r.t_s.size() / 100)) << "the sigma it reports holds";
  EXPECT_LT(t_rate, 3600.0);
  EXPECT_LT(t_res, 6 * 3600.0 - 600.0);
  EXPECT_LT(r.sigma_theta.back(), deg_to_rad(0.01));
}

TEST(EstimatorObservability, ATwoDegreeBiasPresentFromTheStartIsEstimated) {
  LoopConfig cfg;
  cfg.p = fig6_params();
  cfg.p.sensor.theta_bias_rad = deg_to_rad(2.0);
  cfg.duration_s = 25 * 3600.0;
  cfg.law_on_estimate = true;  // the estimator starts from the biased first sample
  const LoopRecord r = run_loop(cfg);
  ASSERT_FALSE(r.diverged);
  std::vector<double> bias_err(r.t_s.size());
  for (size_t i = 0; i < r.t_s.size(); ++i) bias_err[i] = r.bias_hat[i] - deg_to_rad(2.0);
  const double t01 = settled_after(r, bias_err, deg_to_rad(0.1));
  const double t001 = settled_after(r, bias_err, deg_to_rad(0.01));
  std::printf("2 deg bias: within 0.1 deg after %.0f s, within 0.01 deg after %.0f s, final error "
              "%.5f deg; maneuver settles at %.2f h, final %.4f deg\n",
              t01, t001, rad_to_deg(bias_err.back()), r.settle_s / 3600.0,
              rad_to_deg(r.theta_true.back()));
  EXPECT_LT(t01, 3 * 3600.0);
  EXPECT_LT(t001, 8 * 3600.0);
  EXPECT_LT(std::fabs(rad_to_deg(bias_err.back())), 0.002);
  // The law on the estimate is not fooled by the bias (the raw-sample law ends 2 deg off):
  // the tether ends near the target. Near -14 deg Eq. 13 turns an estimate error d into a
  // steady offset of about 3 omega^2 cos(2 theta) / wn^2 = 80 d, so the residual 0.0005 deg
  // of the bias estimate shows as a few hundredths of a degree.
  EXPECT_NEAR(rad_to_deg(r.theta_true.back()), -14.08, 0.1);
  LoopConfig clean = cfg;
  clean.p.sensor.theta_bias_rad = 0.0;
  const double dev = testing::max_deviation_deg(r, run_loop(clean));
  std::printf("2 deg bias: largest deviation from the fault-free path %.4f deg\n", dev);
  EXPECT_LT(dev, 2.0) << "goal: <= 2 deg (the raw-sample law: 19.7 deg)";
  EXPECT_EQ(r.fdi.isolations, 0u);
}

TEST(EstimatorObservability, ResIIsEstimatedWhenTheTruthResistivityIs20PercentOff) {
  LoopConfig cfg;
  cfg.p = fig6_params();
  cfg.p.tether.resistivity_ohm_m *= 1.2;  // truth Res_i 52.33 ohm, the model's 43.61
  cfg.duration_s = 25 * 3600.0;
  cfg.law_on_estimate = true;
  cfg.correct_res_i = true;  // Eq. 13 with the estimated Res_i
  const LoopRecord r = run_loop(cfg);
  ASSERT_FALSE(r.diverged);
  const double truth = truth_physics(cfg.p).derived().res_i_ohm;
  std::vector<double> err(r.t_s.size());
  for (size_t i = 0; i < r.t_s.size(); ++i) err[i] = r.res_i_hat[i] - truth;
  const double t1 = settled_after(r, err, 1.0);
  const double t01 = settled_after(r, err, 0.1);
  std::printf("Res_i 20 %% off (truth %.3f ohm): within 1 ohm after %.0f s, within 0.1 ohm after "
              "%.0f s, final error %.4f ohm; maneuver settles at %.2f h, final %.4f deg\n",
              truth, t1, t01, err.back(), r.settle_s / 3600.0, rad_to_deg(r.theta_true.back()));
  EXPECT_LT(t1, 6 * 3600.0);
  EXPECT_LT(std::fabs(err.back()), 0.1);
  EXPECT_NEAR(rad_to_deg(r.theta_true.back()), -14.08, 0.01);
  EXPECT_EQ(r.fdi.isolations, 0u);
}

// ---------------------------------------------------------------- NaN, missing, guards

Estimator make_estimator() {
  const Params p = fig6_params();
  const Physics ph = model_physics(p);
  return Estimator(ph, p.estimator, 0.0,
                   EstimatorState{deg_to_rad(-82.82), 0.0, 0.0, ph.derived().res_i_ohm});
}

// The rewind (Controller: the snapshot after the last reading) restores exactly what a copy
// of the whole estimator would, for four and five states.
TEST(EstimatorSnapshot, RestoringASnapshotEqualsRestoringACopyOfTheWholeEstimator) {
  for (const int torque_scale : {0, 1}) {
    Params p = fig6_params();
    p.estimator.torque_scale = torque_scale;
    const Physics ph = model_physics(p);
    Estimator est(ph, p.estimator, 0.0,
                  EstimatorState{deg_to_rad(-82.82), 0.0, 0.0, ph.derived().res_i_ohm, 1.0});
    const ResistorInput u{false, 300.0};
    for (int k = 0; k < 5; ++k) {
      est.predict(1.0, u);
      est.update(Measurement{est.state().theta_rad + 1e-4, est.state().rate_rad_s});
    }
    const Estimator copy = est;
    const Estimator::Snapshot snap = est.snapshot();
    for (int k = 0; k < 20; ++k) {  // moves on: time, x, P and the counters
      est.predict(1.0, ResistorInput{false, 100.0 + k});
      est.update(Measurement{est.state().theta_rad - 1e-3, kNaN});
    }
    ASSERT_NE(est.time_s(), copy.time_s());
    est.restore(snap);
    EXPECT_EQ(est.time_s(), copy.time_s()) << torque_scale;
    EXPECT_EQ(est.covariance5(), copy.covariance5()) << torque_scale;
    const EstimatorState a = est.state(), b = copy.state();
    EXPECT_EQ(a.theta_rad, b.theta_rad);
    EXPECT_EQ(a.rate_rad_s, b.rate_rad_s);
    EXPECT_EQ(a.bias_rad, b.bias_rad);
    EXPECT_EQ(a.res_i_ohm, b.res_i_ohm);
    EXPECT_EQ(a.torque_scale, b.torque_scale);
    EXPECT_EQ(est.diverged(), copy.diverged());
    EXPECT_EQ(est.counters().predicts, copy.counters().predicts);
    EXPECT_EQ(est.counters().updates, copy.counters().updates);
    EXPECT_EQ(est.counters().gated, copy.counters().gated);
    // And both go on alike.
    Estimator c2 = copy;
    est.predict(1.0, u);
    c2.predict(1.0, u);
    EXPECT_EQ(est.covariance5(), c2.covariance5()) << torque_scale;
    EXPECT_EQ(est.state().theta_rad, c2.state().theta_rad) << torque_scale;
  }
}

TEST(EstimatorSamples, ASampleWithoutAnyComponentIsPredictOnlyAndChangesNothing) {
  Estimator est = make_estimator();
  const EstimatorState before = est.state();
  const Estimator::Mat4 P = est.covariance();
  for (const Measurement z : {Measurement{}, Measurement{kNaN, kNaN}, Measurement{kInf, -kInf},
                              Measurement{kNaN, kInf}}) {
    const UpdateResult r = est.update(z);
    EXPECT_EQ(r.status, UpdateStatus::NoData);
    EXPECT_EQ(r.test.dof, 0);
  }
  EXPECT_EQ(est.state().theta_rad, before.theta_rad);
  EXPECT_EQ(est.state().bias_rad, before.bias_rad);
  EXPECT_EQ(est.covariance(), P);
  EXPECT_EQ(est.counters().no_data, 4u);
  EXPECT_EQ(est.counters().updates, 0u);
}

TEST(EstimatorSamples, AMissingComponentGivesAOneDofUpdateWithTheOtherChannel) {
  Estimator est = make_estimator();
  const double s_rate = est.sigma_rate_rad_s();
  const double s_theta = est.sigma_theta_rad();
  UpdateResult r = est.update(Measurement{kNaN, 1e-6});  // rate only
  EXPECT_EQ(r.status, UpdateStatus::Accepted);
  EXPECT_EQ(r.test.dof, 1);
  EXPECT_NEAR(r.test.bound, 15.137, 1e-3) << "chi-square 1 dof at 1e-4";
  EXPECT_LT(est.sigma_rate_rad_s(), 0.1 * s_rate);
  EXPECT_EQ(est.sigma_theta_rad(), s_theta) << "a rate sample alone says nothing about theta yet";
  r = est.update(Measurement{deg_to_rad(-82.8), kNaN});  // angle only
  EXPECT_EQ(r.status, UpdateStatus::Accepted);
  EXPECT_EQ(r.test.dof, 1);
  EXPECT_LT(est.sigma_theta_rad(), s_theta);
  r = est.update(Measurement{deg_to_rad(-82.8), 1e-6});
  EXPECT_EQ(r.test.dof, 2);
  EXPECT_NEAR(r.test.bound, 18.421, 1e-3) << "chi-square 2 dof at 1e-4";
}

TEST(EstimatorSamples, AnAngleNearPlusMinusPiIsComparedWrapped) {
  const Params p = fig6_params();
  const Physics ph = model_physics(p);
  Estimator est(ph, p.estimator, 0.0, EstimatorState{3.14159, 0.0, 0.0, ph.derived().res_i_ohm});
  const InnovationTest t = est.test(Measurement{-3.14159, 0.0});
  EXPECT_NEAR(t.innovation_theta_rad, 2.0 * 3.14159265358979 - 2.0 * 3.14159, 1e-9);
  EXPECT_TRUE(t.consistent);
}

TEST(EstimatorSamples, AnOutrageousSampleIsGatedAndChangesNothing) {
  Estimator est = make_estimator();
  for (int k = 0; k < 100; ++k) {  // settle the covariance on good samples at rest
    est.update(Measurement{deg_to_rad(-82.82), 0.0});
    est.predict(1.0, plant::equilibrium_input(model_physics(fig6_params()), deg_to_rad(-82.82)));
  }
  const EstimatorState before = est.state();
  for (const Measurement z : {Measurement{deg_to_rad(-70.0), 0.0}, Measurement{10.0, 0.0},
                              Measurement{deg_to_rad(-82.82), 1e300}}) {
    const UpdateResult r = est.update(z);
    EXPECT_EQ(r.status, UpdateStatus::Gated);
    EXPECT_FALSE(r.test.consistent);
  }
  EXPECT_EQ(est.state().theta_rad, before.theta_rad);
  EXPECT_EQ(est.counters().gated, 3u);
}

TEST(EstimatorPredict, RejectsNonFiniteNegativeAndTooLongStepsAndInvalidInputs) {
  Estimator est = make_estimator();
  const EstimatorState before = est.state();
  const ResistorInput ok{false, 101.0};
  EXPECT_FALSE(est.predict(kNaN, ok));
  EXPECT_FALSE(est.predict(kInf, ok));
  EXPECT_FALSE(est.predict(-1.0, ok));
  EXPECT_FALSE(est.predict(Estimator::kMaxPredictS * 1.001, ok));
  EXPECT_FALSE(est.predict(1.0, ResistorInput{false, kNaN}));
  EXPECT_FALSE(est.predict(1.0, ResistorInput{false, -1.0}));
  EXPECT_FALSE(est.predict(1.0, ResistorInput{false, kInf}));
  EXPECT_EQ(est.counters().predicts_rejected, 7u);
  EXPECT_EQ(est.time_s(), 0.0);
  EXPECT_EQ(est.state().theta_rad, before.theta_rad);
  EXPECT_TRUE(est.predict(0.0, ok));
  EXPECT_EQ(est.time_s(), 0.0);
  EXPECT_TRUE(est.predict(1.0, ResistorInput{true, 0.0}));  // open circuit
  EXPECT_TRUE(est.predict(Estimator::kMaxPredictS, ok));    // one hour in 1 s substeps
  EXPECT_EQ(est.time_s(), 1.0 + Estimator::kMaxPredictS);
  EXPECT_FALSE(est.diverged());
}

TEST(EstimatorPredict, WithoutNoiseThePredictionIsThePlantsOwnStep) {
  // Res_i estimate = the model's: the state follows rk4_step exactly, so a coasting estimator on
  // a perfect model does not drift from the plant at all.
  const Params p = fig6_params();
  const Physics ph = model_physics(p);
  Estimator est(ph, p.estimator, 0.0,
                EstimatorState{deg_to_rad(-60.0), 3e-5, 0.0, ph.derived().res_i_ohm});
  TetherState x{deg_to_rad(-60.0), 3e-5};
  const ResistorInput u{false, 300.0};
  for (int k = 0; k < 3000; ++k) {
    x = rk4_step(ph, k, x, u, 1.0);
    ASSERT_TRUE(est.predict(1.0, u));
  }
  EXPECT_NEAR(est.estimate().theta_rad, wrap_angle_rad(x.theta_rad), 1e-12);
  EXPECT_NEAR(est.estimate().rate_rad_s, x.rate_rad_s, 1e-15);
}

TEST(EstimatorPredict, TheCovarianceGrowsInPredictAndStaysSymmetric) {
  Estimator est = make_estimator();
  const ResistorInput u{false, 101.138};
  double last = est.sigma_theta_rad();
  for (int k = 0; k < 50; ++k) {
    ASSERT_TRUE(est.predict(600.0, u));
    const Estimator::Mat4& P = est.covariance();
    EXPECT_EQ(P, P.transpose());
    EXPECT_GE(Eigen::SelfAdjointEigenSolver<Estimator::Mat4>(P).eigenvalues().minCoeff(),
              -1e-12 * P.norm());
    last = est.sigma_theta_rad();
  }
  EXPECT_GT(last, 0.01);
  EXPECT_LE(est.sigma_theta_rad(), 3.1415927) << "capped at pi";
}

TEST(EstimatorPredictSwitch, EqualInputsAreOnePredictAndAnInvalidInputChangesNothing) {
  Estimator a = make_estimator();
  Estimator b = make_estimator();
  const ResistorInput u{false, 206.0};
  ASSERT_TRUE(a.predict(10.0, u));
  ASSERT_TRUE(b.predict_switch(10.0, u, u));
  EXPECT_EQ(a.state().theta_rad, b.state().theta_rad);
  EXPECT_EQ(a.covariance(), b.covariance());
  EXPECT_EQ(b.counters().switch_predicts, 0u);
  const EstimatorState before = b.state();
  EXPECT_FALSE(b.predict_switch(10.0, u, ResistorInput{false, kNaN}));
  EXPECT_FALSE(b.predict_switch(10.0, ResistorInput{false, -1.0}, u));
  EXPECT_FALSE(b.predict_switch(kNaN, u, ResistorInput{false, 2009.0}));
  EXPECT_EQ(b.state().theta_rad, before.theta_rad);
  EXPECT_EQ(b.time_s(), 10.0);
}

TEST(EstimatorPredictSwitch, ASwitchIsPredictedAtMidIntervalWithTheSwitchTimeAsInputNoise) {
  // The state: half the interval on each input. The covariance: the two halves' propagation
  // plus (dt^2 / 12) d d^T at mid-interval, d the rate derivative's change; the rate variance
  // grows by about dt^2 / 12 * d^2 over the constant-input prediction, and the truth of a switch
  // anywhere in the interval stays within a few of the predicted sigmas.
  Params p = fig6_params();
  p.estimator.init_theta_sigma_rad = 1e-8;  // a known start: the switch's noise dominates
  p.estimator.init_rate_sigma_rad_s = 1e-11;
  p.estimator.init_res_i_sigma_ohm = 1e-3;
  const Physics ph = model_physics(p);
  const EstimatorState x0{deg_to_rad(-82.82), 0.0, 0.0, ph.derived().res_i_ohm};
  const ResistorInput hi{false, 2009.0}, lo{false, 206.0};
  constexpr double dt = 10.0;
  Estimator sw(ph, p.estimator, 0.0, x0);
  ASSERT_TRUE(sw.predict_switch(dt, hi, lo));
  EXPECT_EQ(sw.counters().switch_predicts, 1u);
  EXPECT_EQ(sw.counters().predicts, 1u);
  EXPECT_DOUBLE_EQ(sw.time_s(), dt);
  Estimator halves(ph, p.estimator, 0.0, x0);
  ASSERT_TRUE(halves.predict(dt / 2, hi));
  ASSERT_TRUE(halves.predict(dt / 2, lo));
  EXPECT_EQ(sw.state().theta_rad, halves.state().theta_rad);
  EXPECT_EQ(sw.state().rate_rad_s, halves.state().rate_rad_s);
  const auto acc = [&](const ResistorInput& u) {
    return ph.derivatives_conductance(0.0, TetherState{x0.theta_rad, 0.0},
                                      1.0 / (u.res_u_ohm + ph.derived().res_i_ohm)).rate_rad_s;
  };
  const double d = acc(hi) - acc(lo);
  const double added = sw.covariance()(1, 1) - halves.covariance()(1, 1);
  EXPECT_NEAR(added, dt * dt / 12.0 * d * d, 0.05 * dt * dt / 12.0 * d * d);
  const Estimator::Mat4& P = sw.covariance();
  EXPECT_EQ(P, P.transpose());
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Estimator::Mat4>(P).eigenvalues().minCoeff(), -1e-12 * P.norm());
  for (const double t_switch : {0.0, 2.5, 5.0, 7.5, 10.0}) {
    TetherState x{x0.theta_rad, 0.0};
    if (t_switch > 0.0) x = rk4_step(ph, 0.0, x, hi, t_switch);
    if (t_switch < dt) x = rk4_step(ph, t_switch, x, lo, dt - t_switch);
    const double err = x.rate_rad_s - sw.state().rate_rad_s;
    EXPECT_LT(std::fabs(err), 2.0 * sw.sigma_rate_rad_s()) << "switch at " << t_switch << " s";
    if (t_switch == 0.0 || t_switch == dt) {
      EXPECT_GT(std::fabs(err), 1.0 * sw.sigma_rate_rad_s()) << "an end of the interval is off the middle";
    }
  }
}

TEST(EstimatorPredictSwitch, TheMidIntervalSwitchIsTheSwitchAtHalfTheIntervalBitForBit) {
  const ResistorInput hi{false, 2009.0}, lo{false, 206.0};
  Estimator mid = make_estimator(), at = make_estimator();
  ASSERT_TRUE(mid.predict_switch(10.0, hi, lo));
  ASSERT_TRUE(at.predict_switch_at(10.0, 5.0, 100.0 / 12.0, hi, lo));
  EXPECT_EQ(mid.state().theta_rad, at.state().theta_rad);
  EXPECT_EQ(mid.state().rate_rad_s, at.state().rate_rad_s);
  EXPECT_EQ(mid.state().res_i_ohm, at.state().res_i_ohm);
  EXPECT_EQ(mid.covariance(), at.covariance());
  EXPECT_EQ(at.counters().switch_predicts, 1u);
  EXPECT_EQ(at.counters().predicts, 1u);
}

TEST(EstimatorPredictSwitch, AKnownSwitchAtAnEndIsThatInputsPredictionAndBadTimesAreRejected) {
  const ResistorInput hi{false, 2009.0}, lo{false, 206.0};
  Estimator start = make_estimator(), whole_after = make_estimator();
  ASSERT_TRUE(start.predict_switch_at(10.0, 0.0, 0.0, hi, lo));  // switched at the interval's start
  ASSERT_TRUE(whole_after.predict(10.0, lo));
  EXPECT_EQ(start.state().theta_rad, whole_after.state().theta_rad);
  EXPECT_EQ(start.state().rate_rad_s, whole_after.state().rate_rad_s);
  EXPECT_EQ(start.covariance(), whole_after.covariance()) << "no switch-time noise when the instant is known";
  Estimator end = make_estimator(), whole_before = make_estimator();
  ASSERT_TRUE(end.predict_switch_at(10.0, 10.0, 0.0, hi, lo));
  ASSERT_TRUE(whole_before.predict(10.0, hi));
  EXPECT_EQ(end.state().rate_rad_s, whole_before.state().rate_rad_s);
  EXPECT_EQ(end.covariance(), whole_before.covariance());
  Estimator b = make_estimator();
  const EstimatorState x = b.state();
  for (const auto& [sw, var] : {std::pair{-0.1, 0.0}, std::pair{10.1, 0.0}, std::pair{kNaN, 0.0},
                                std::pair{5.0, -1.0}, std::pair{5.0, kInf}, std::pair{5.0, kNaN}}) {
    EXPECT_FALSE(b.predict_switch_at(10.0, sw, var, hi, lo)) << sw << " " << var;
  }
  EXPECT_EQ(b.counters().predicts_rejected, 6u);
  EXPECT_EQ(b.state().theta_rad, x.theta_rad);
  EXPECT_EQ(b.time_s(), 0.0);
}

TEST(CommandSwitch, TheSwitchIsAtThePlantStepTheCommandArrivedIn) {
  // Sensor instants every 10 s, plant steps of 3 s from each: the grid 0 3 6 9 | 10 13 16 19 | 20 ...
  const auto cs = [](double t0, double t1, double sent, double margin) {
    return command_switch(t0, t1, sent, margin, 10.0, 3.0);
  };
  CommandSwitch r = cs(10.0, 20.0, 14.0, 0.5);  // arrives in [14, 14.5]: the step from 13
  EXPECT_TRUE(r.known);
  EXPECT_DOUBLE_EQ(r.at_s, 3.0);
  EXPECT_EQ(r.var_s2, 0.0);
  r = cs(10.0, 20.0, 19.5, 0.5);  // the period's last, partial step 19..20
  EXPECT_DOUBLE_EQ(r.at_s, 9.0);
  EXPECT_EQ(r.var_s2, 0.0);
  r = cs(10.0, 20.0, 15.8, 0.8);  // [15.8, 16.6]: before 16 with p = 0.25, else from 16
  EXPECT_TRUE(r.known);
  EXPECT_NEAR(r.at_s, 0.25 * 3.0 + 0.75 * 6.0, 1e-12);
  EXPECT_NEAR(r.var_s2, 0.25 * 0.75 * 9.0, 1e-12);
  r = cs(10.0, 20.0, 19.8, 0.5);  // the next grid point is the interval's end: it arrived before
  EXPECT_DOUBLE_EQ(r.at_s, 9.0);
  EXPECT_EQ(r.var_s2, 0.0);
  r = cs(10.0, 20.0, 10.0, 0.0);  // exactly at the start: from the start
  EXPECT_TRUE(r.known);
  EXPECT_EQ(r.at_s, 0.0);
  EXPECT_EQ(r.var_s2, 0.0);
  // Left before the interval (it arrived after the sample at t0 or was sent again): the whole
  // interval, also when its window crossed the sample instant t0.
  r = cs(10.0, 20.0, 9.5, 0.8);
  EXPECT_TRUE(r.known);
  EXPECT_EQ(r.at_s, 0.0);
  EXPECT_EQ(r.var_s2, 0.0);
  r = cs(10.0, 20.0, 2.0, 0.5);
  EXPECT_TRUE(r.known);
  EXPECT_EQ(r.at_s, 0.0);
  // ... unless the window reaches a grid point after t0 (an interval that starts between two):
  // [11.5, 13.2] holds 13, p = 1.5 / 1.7 before it, the switch at 12 or 13.
  r = cs(12.0, 20.0, 11.5, 1.7);
  EXPECT_TRUE(r.known);
  EXPECT_NEAR(r.at_s, (1.0 - 1.5 / 1.7) * 1.0, 1e-12);
  EXPECT_NEAR(r.var_s2, (1.5 / 1.7) * (0.2 / 1.7), 1e-12);
  EXPECT_DOUBLE_EQ(cs(0.0, 20.0, 14.0, 0.0).at_s, 13.0) << "an interval over two sample periods";
  EXPECT_FALSE(cs(10.0, 20.0, 20.5, 0.1).known) << "left after the interval";
  EXPECT_FALSE(cs(10.0, 20.0, kNaN, 0.1).known) << "no departure time";
  EXPECT_FALSE(cs(10.0, 20.0, 14.0, -1.0).known);
  EXPECT_FALSE(cs(20.0, 20.0, 20.0, 0.0).known) << "an empty interval";
  EXPECT_FALSE(command_switch(10.0, 20.0, 14.0, 0.1, 0.0, 3.0).known);
  EXPECT_FALSE(command_switch(10.0, 20.0, 14.0, 0.1, 10.0, kNaN).known);
  // Steps as long as the period (the campaign): from the sample instant before the arrival.
  r = command_switch(30.0, 40.0, 37.0, 0.9, 10.0, 10.0);
  EXPECT_EQ(r.at_s, 0.0);
  EXPECT_EQ(r.var_s2, 0.0);
}

// ---------------------------------------------------------------- the law on the estimate

TEST(EstimatorClosedLoop, Fig6SettlesWithTheLawActingOnTheEstimate) {
  LoopConfig cfg;
  cfg.p = fig6_params();
  const LoopRecord r = run_loop(cfg);
  ASSERT_FALSE(r.diverged);
  double worst_err = 0.0;
  for (double e : r.theta_err) worst_err = std::fmax(worst_err, std::fabs(e));
  std::printf("Fig. 6 on the estimate: settles (0.1 deg) at %.3f h, final %.4f deg, Res_u %.1f .. "
              "%.1f ohm, largest |theta_hat - theta| %.5f deg, %llu gated\n",
              r.settle_s / 3600.0, rad_to_deg(r.theta_true.back()), r.min_cmd, r.max_cmd,
              rad_to_deg(worst_err), static_cast<unsigned long long>(r.est.gated));
  EXPECT_NEAR(r.settle_s / 3600.0, 14.4, 0.5) << "reference: within 0.1 deg after 14.4 h";
  EXPECT_NEAR(rad_to_deg(r.theta_true.back()), -14.08, 0.01);
  EXPECT_GT(r.min_cmd, 100.0) << "reference 106.5 .. 545.4 ohm";
  EXPECT_LT(r.max_cmd, 546.0);
  EXPECT_EQ(r.saturated_s, 0.0);
  EXPECT_EQ(r.fdi.isolations, 0u);
}

TEST(EstimatorClosedLoop, RidesThroughAFiftyMinuteDropoutOnItsPrediction) {
  LoopConfig clean;
  clean.p = fig6_params();
  LoopConfig faulty = clean;
  faulty.inject = [](plant::Plant& pl, double t) {
    if (t == 10000.0) pl.set_sensor_fault(plant::SensorFault::Dropout, 0.0, 3000.0);
  };
  const LoopRecord a = run_loop(clean);
  const LoopRecord b = run_loop(faulty);
  ASSERT_FALSE(b.diverged);
  const double dev = testing::max_deviation_deg(a, b);
  double sigma_end = 0.0;
  for (size_t i = 0; i < b.t_s.size(); ++i) {
    if (b.t_s[i] < 13000.0) sigma_end = b.sigma_theta[i];
  }
  std::printf("50-min dropout: largest deviation from the fault-free path %.5f deg; sigma(theta) "
              "at its end %.5f deg; coasted %llu s, SAFE %llu s; settles at %.3f h, final %.4f deg\n",
              dev, rad_to_deg(sigma_end), static_cast<unsigned long long>(b.fdi.coast_steps),
              static_cast<unsigned long long>(b.fdi.safe_steps), b.settle_s / 3600.0,
              rad_to_deg(b.theta_true.back()));
  EXPECT_LT(dev, 1.0) << "goal: <= 1 deg";
  EXPECT_EQ(b.fdi.safe_entries, 0u);
  EXPECT_GE(b.fdi.coast_steps, 2990u);
  EXPECT_EQ(b.fdi.recoveries, 1u);
  EXPECT_NEAR(b.settle_s / 3600.0, 14.4, 0.5);
  EXPECT_NEAR(rad_to_deg(b.theta_true.back()), -14.08, 0.01);
}

// ---------------------------------------------------------------- covariance propagation

// propagate_covariance (F's two nonzero rows only) against the dense F P F^T + Q h of the
// header's equations, for random covariances spanning decades and Jacobians of all signs: the
// same products and sums, so equal to the rounding of the dense form (the build compared bit for
// bit; here within 8 ulp of the magnitudes |F| |P| |F|^T + Q h, so another Eigen's order passes).
template <int N>
void expect_propagation_equals_dense() {
  using Mat = Eigen::Matrix<double, N, N>;
  using Vec = Eigen::Matrix<double, N, 1>;
  std::mt19937_64 rng(77);
  std::normal_distribution<double> n01(0.0, 1.0);
  int exact = 0;
  constexpr int kTrials = 2000;
  for (int trial = 0; trial < kTrials; ++trial) {
    const Mat L = Mat::NullaryExpr([&] { return n01(rng); });
    Mat P = L * L.transpose();
    Vec scale;
    for (int i = 0; i < N; ++i) scale(i) = std::exp(4.0 * n01(rng));
    P = (scale.asDiagonal() * P * scale.asDiagonal()).eval();
    const Vec q = Vec::NullaryExpr([&] { return std::fabs(n01(rng)); });
    const double h = trial % 2 ? 1.0 : std::fabs(n01(rng));
    double a1[N] = {};
    const double mag = trial % 3 ? 1e-3 : 1.0;
    for (int j = 0; j < N; ++j) a1[j] = j == 2 ? 0.0 : mag * n01(rng);
    Mat A = Mat::Zero();
    A(0, 1) = 1.0;
    for (int j = 0; j < N; ++j) A(1, j) = a1[j];
    const Mat Ah = A * h;
    const Mat Ah2 = Ah * Ah;
    const Mat F = Mat::Identity() + Ah + 0.5 * Ah2 + (1.0 / 6.0) * Ah2 * Ah;
    const Mat dense = F * P * F.transpose() + (q * h).asDiagonal().toDenseMatrix();
    const Mat mag_fpf = F.cwiseAbs() * P.cwiseAbs() * F.cwiseAbs().transpose() +
                        (q * h).asDiagonal().toDenseMatrix();
    Mat S = P;
    propagate_covariance<N>(S, a1, h, q);
    bool same = true;
    for (int i = 0; i < N; ++i) {
      for (int j = 0; j < N; ++j) {
        ASSERT_LE(std::fabs(S(i, j) - dense(i, j)), 8.0 * 2.2e-16 * mag_fpf(i, j))
            << "N " << N << " trial " << trial << " (" << i << ", " << j << ")";
        same = same && S(i, j) == dense(i, j);
      }
    }
    exact += same;
  }
  std::printf("N = %d: %d of %d propagations bit for bit the dense form's\n", N, exact, kTrials);
}

TEST(EstimatorPropagation, TheTwoRowCovariancePropagationIsTheDenseProductsForFourAndFiveStates) {
  expect_propagation_equals_dense<4>();
  expect_propagation_equals_dense<5>();
}

}  // namespace
}  // namespace tether::fw
