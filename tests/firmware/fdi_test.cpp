// Fault detection and isolation on the innovations (firmware/fdi.hpp): the monitor's rules
// with plain calls, then each sensor fault on the truth plant mid-maneuver (faults at 10000 s,
// cleared at 13000 s, as in the fault campaign): detected, the sensor isolated, the maneuver
// flown on the prediction, the sensor trusted again after the documented count; a dropout that
// does not end leads to SAFE once sigma(theta2) passes the bound.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "tests/firmware/estimator_loop.hpp"

namespace tether::fw {
namespace {

using testing::fig6_params;
using testing::LoopConfig;
using testing::LoopRecord;
using testing::run_loop;

InnovationTest good() {
  InnovationTest t;
  t.dof = 2;
  t.nis = 1.0;
  t.bound = 18.4;
  t.consistent = true;
  return t;
}
InnovationTest bad() {
  InnovationTest t = good();
  t.nis = 100.0;
  t.consistent = false;
  return t;
}
InnovationTest none() { return InnovationTest{}; }

TEST(FaultMonitor, IsolatesAfterThePersistenceCountOfGatedSamples) {
  EstimatorParams e;
  FaultMonitor m(e);
  EXPECT_TRUE(m.step(good(), 1e-4).use_sample);
  for (uint32_t i = 1; i < e.fdi_persist_samples; ++i) {
    const FdiOutput o = m.step(bad(), 1e-4);
    EXPECT_EQ(o.health, SensorHealth::Suspect);
    EXPECT_EQ(o.decision, FdiDecision::Estimate);
    EXPECT_FALSE(o.use_sample);
  }
  const FdiOutput o = m.step(bad(), 1e-4);
  EXPECT_TRUE(o.isolated_now);
  EXPECT_EQ(o.health, SensorHealth::Isolated);
  EXPECT_EQ(o.cause, FdiCause::Inconsistent);
  EXPECT_EQ(o.decision, FdiDecision::Coast);
}

TEST(FaultMonitor, AGoodSampleBetweenGatedOnesResetsTheCount) {
  EstimatorParams e;
  FaultMonitor m(e);
  for (int k = 0; k < 100; ++k) {
    m.step(bad(), 1e-4);
    m.step(bad(), 1e-4);
    const FdiOutput o = m.step(good(), 1e-4);
    EXPECT_TRUE(o.use_sample);
    EXPECT_EQ(o.health, SensorHealth::Trusted);
  }
  EXPECT_EQ(m.counters().isolations, 0u);
}

TEST(FaultMonitor, MissingSamplesIsolateAndCoastThenSafeWhenSigmaPassesTheBound) {
  EstimatorParams e;
  FaultMonitor m(e);
  for (uint32_t i = 0; i < e.fdi_persist_samples; ++i) m.step(none(), 1e-4);
  EXPECT_EQ(m.health(), SensorHealth::Isolated);
  EXPECT_EQ(m.step(none(), 0.5 * e.fdi_coast_sigma_theta_rad).decision, FdiDecision::Coast);
  const FdiOutput o = m.step(none(), 1.01 * e.fdi_coast_sigma_theta_rad);
  EXPECT_EQ(o.decision, FdiDecision::Safe);
  EXPECT_EQ(o.cause, FdiCause::Missing);
  // Latched while isolated, even if sigma shrinks.
  EXPECT_EQ(m.step(none(), 1e-6).decision, FdiDecision::Safe);
  EXPECT_EQ(m.counters().safe_entries, 1u);
}

TEST(FaultMonitor, BeforeSigmaFirstMeetsTheBoundAnIsolationCoastsUntilSigmaGrewByTheBound) {
  // The start-up rule (fdi.hpp): an unconverged filter (sigma above the bound since it started)
  // is no reason for SAFE by itself; the coast ends once sigma grew by the bound.
  EstimatorParams e;
  const double b = e.fdi_coast_sigma_theta_rad;
  FaultMonitor m(e);
  EXPECT_TRUE(m.step(good(), 10.0 * b).use_sample);
  EXPECT_FALSE(m.converged());
  for (uint32_t i = 0; i < e.fdi_persist_samples; ++i) m.step(none(), 10.0 * b);
  ASSERT_EQ(m.health(), SensorHealth::Isolated);
  EXPECT_EQ(m.decision(), FdiDecision::Coast);
  EXPECT_DOUBLE_EQ(m.safe_sigma(), 11.0 * b);
  EXPECT_EQ(m.step(none(), 10.99 * b).decision, FdiDecision::Coast);
  EXPECT_EQ(m.step(none(), 11.01 * b).decision, FdiDecision::Safe);
  EXPECT_EQ(m.counters().startup_coast_steps, 2u);
  EXPECT_EQ(m.counters().safe_entries, 1u);

  // Once sigma has met the bound, the bound itself ends a coast (no start-up allowance).
  FaultMonitor c(e);
  c.step(good(), 10.0 * b);
  c.step(good(), 0.9 * b);
  EXPECT_TRUE(c.converged());
  c.step(good(), 2.0 * b);  // sigma may rise again (a reacquisition): still converged
  EXPECT_TRUE(c.converged());
  for (uint32_t i = 0; i < e.fdi_persist_samples; ++i) c.step(none(), 0.9 * b);
  EXPECT_EQ(c.decision(), FdiDecision::Coast);
  EXPECT_DOUBLE_EQ(c.safe_sigma(), b);
  EXPECT_EQ(c.step(none(), 1.01 * b).decision, FdiDecision::Safe);
  EXPECT_EQ(c.counters().startup_coast_steps, 0u);
}

TEST(FaultMonitor, RecoversAfterExactlyTheRecoverCountOfConsistentSamples) {
  EstimatorParams e;
  FaultMonitor m(e);
  for (uint32_t i = 0; i < e.fdi_persist_samples; ++i) m.step(bad(), 1e-4);
  ASSERT_EQ(m.health(), SensorHealth::Isolated);
  // A gated sample in the streak restarts it; a missing one neither counts nor resets it.
  for (uint32_t i = 0; i + 1 < e.fdi_recover_samples; ++i) EXPECT_FALSE(m.step(good(), 1e-4).use_sample);
  m.step(bad(), 1e-4);
  for (uint32_t i = 0; i + 1 < e.fdi_recover_samples; ++i) {
    const FdiOutput o = m.step(good(), 1e-4);
    EXPECT_FALSE(o.use_sample);
    EXPECT_EQ(o.decision, FdiDecision::Coast);
  }
  m.step(none(), 1e-4);
  const FdiOutput last = m.step(good(), 1e-4);
  EXPECT_TRUE(last.recovered_now);
  EXPECT_FALSE(last.use_sample) << "the sample that completes the count is not yet used";
  EXPECT_EQ(last.health, SensorHealth::Trusted);
  EXPECT_EQ(last.decision, FdiDecision::Estimate);
  EXPECT_TRUE(m.step(good(), 1e-4).use_sample);
  EXPECT_EQ(m.counters().recoveries, 1u);
}

TEST(FaultMonitor, NeverUsesAnInconsistentSample) {
  EstimatorParams e;
  FaultMonitor m(e);
  for (int k = 0; k < 1000; ++k) {
    const InnovationTest t = (k * 7919) % 5 == 0 ? bad() : (k % 11 == 0 ? none() : good());
    const FdiOutput o = m.step(t, 1e-4);
    if (o.use_sample) {
      EXPECT_TRUE(t.consistent);
      EXPECT_NE(o.health, SensorHealth::Isolated);
    }
  }
}

// ---------------------------------------------------------------- faults on the truth plant

constexpr double kOnset = 10000.0;
constexpr double kClear = 13000.0;

struct FaultRun {
  LoopRecord r;
  double detect_s = -1;    // onset -> first Isolated sample
  double recover_s = -1;   // clear -> Trusted again
  double deviation_deg = 0;  // largest |theta| deviation from the fault-free path
  double est_err_deg = 0;    // largest |theta_hat - theta| during the fault
};

const LoopRecord& clean_run() {
  static const LoopRecord r = [] {
    LoopConfig c;
    c.p = fig6_params();
    return run_loop(c);
  }();
  return r;
}

FaultRun run_fault(const LoopConfig& cfg, const char* name) {
  FaultRun f;
  f.r = run_loop(cfg);
  const long onset = static_cast<long>(kOnset), clear = static_cast<long>(kClear);
  const long iso = testing::first_index(f.r, onset, [&](long i) {
    return f.r.health[i] == SensorHealth::Isolated;
  });
  if (iso >= 0) f.detect_s = f.r.t_s[iso] - kOnset;
  const long back = testing::first_index(f.r, clear, [&](long i) {
    return f.r.health[i] == SensorHealth::Trusted;
  });
  if (back >= 0) f.recover_s = f.r.t_s[back] - kClear;
  f.deviation_deg = testing::max_deviation_deg(f.r, clean_run());
  for (long i = onset; i < clear + 600 && i < static_cast<long>(f.r.t_s.size()); ++i) {
    f.est_err_deg = std::fmax(f.est_err_deg, rad_to_deg(std::fabs(f.r.theta_err[i])));
  }
  std::printf("%-22s detected after %5.0f s, trusted again %5.0f s after it cleared; coasted %5llu "
              "s, SAFE %llu s; deviation from the fault-free path %.5f deg, largest estimate "
              "error %.5f deg; final %.4f deg\n",
              name, f.detect_s, f.recover_s, static_cast<unsigned long long>(f.r.fdi.coast_steps),
              static_cast<unsigned long long>(f.r.fdi.safe_steps), f.deviation_deg,
              f.est_err_deg, rad_to_deg(f.r.theta_true.back()));
  return f;
}

LoopConfig with_sensor_fault(plant::SensorFault kind, double value) {
  LoopConfig c;
  c.p = fig6_params();
  c.inject = [kind, value](plant::Plant& pl, double t) {
    if (t == kOnset) {
      const double v = kind == plant::SensorFault::StuckAt ? pl.state().x.theta_rad : value;
      pl.set_sensor_fault(kind, v, kClear - kOnset);
    }
  };
  return c;
}

void expect_ridden_through(const FaultRun& f, double max_detect_s, double goal_deg) {
  EXPECT_GE(f.detect_s, 0.0) << "never isolated";
  EXPECT_LE(f.detect_s, max_detect_s);
  EXPECT_EQ(f.r.fdi.safe_entries, 0u) << "coasted, not SAFE";
  EXPECT_GE(f.recover_s, 0.0) << "never trusted again";
  EXPECT_LE(f.recover_s, 31.0) << "fdi_recover_samples = 30 after the first clean sample";
  EXPECT_LT(f.deviation_deg, goal_deg);
  EXPECT_NEAR(rad_to_deg(f.r.theta_true.back()), -14.08, 0.01);
  EXPECT_FALSE(f.r.diverged);
}

TEST(FdiOnThePlant, ABiasStepOfTenDegreesIsIsolatedWithinThePersistenceCount) {
  const FaultRun f = run_fault(with_sensor_fault(plant::SensorFault::BiasStep, deg_to_rad(10.0)),
                               "bias step 10 deg");
  expect_ridden_through(f, 3.0, 2.0);
}

TEST(FdiOnThePlant, ASensorStuckAtAPlausibleValueWithZeroRateIsIsolated) {
  const FaultRun f = run_fault(with_sensor_fault(plant::SensorFault::StuckAt, 0.0), "stuck at value");
  expect_ridden_through(f, 3.0, 2.0);
}

TEST(FdiOnThePlant, ASensorHoldingItsLastReadingIsIsolated) {
  const FaultRun f = run_fault(with_sensor_fault(plant::SensorFault::StuckHold, 0.0), "hold last reading");
  expect_ridden_through(f, 30.0, 1.0);
}

TEST(FdiOnThePlant, ANoiseBurstIsIsolatedAndNotTrustedDuringIt) {
  const FaultRun f = run_fault(with_sensor_fault(plant::SensorFault::NoiseBurst, 0.2), "noise burst 0.2 rad");
  expect_ridden_through(f, 3.0, 1.0);
  EXPECT_EQ(f.r.fdi.recoveries, 1u) << "no recovery while the burst lasts";
}

TEST(FdiOnThePlant, NaNReadingsAreMissingSamplesAndTheManeuverCoasts) {
  const FaultRun f = run_fault(with_sensor_fault(plant::SensorFault::NotANumber, 0.0), "NaN angle");
  // The rate channel still arrives: 1-dof updates keep the estimate, no isolation needed.
  EXPECT_EQ(f.r.fdi.safe_entries, 0u);
  EXPECT_LT(f.deviation_deg, 1.0);
  EXPECT_NEAR(rad_to_deg(f.r.theta_true.back()), -14.08, 0.01);
}

TEST(FdiOnThePlant, AnOutOfRangeReadingIsGatedAndIsolated) {
  const FaultRun f = run_fault(with_sensor_fault(plant::SensorFault::OutOfRange, 10.0), "out of range");
  expect_ridden_through(f, 3.0, 1.0);
}

TEST(FdiOnThePlant, ADropoutIsCoastedThroughAndRecovered) {
  const FaultRun f = run_fault(with_sensor_fault(plant::SensorFault::Dropout, 0.0), "dropout 50 min");
  expect_ridden_through(f, 3.0, 1.0);
  EXPECT_EQ(f.r.health[static_cast<size_t>(kOnset) + 1], SensorHealth::Suspect);
}

TEST(FdiOnThePlant, AFrozenPlantIsCoastedThroughAndRecovered) {
  // A plant process stopped for 500 s of simulation time (5 s wall at 100x): no samples, and
  // the setpoints sent meanwhile are not applied (the plant holds its last one).
  LoopConfig c;
  c.p = fig6_params();
  c.freeze_from_s = kOnset;
  c.freeze_to_s = kOnset + 500.0;
  const FaultRun f = run_fault(c, "frozen plant 500 s");
  EXPECT_EQ(f.detect_s, 2.0) << "isolated at the third missing sample";
  EXPECT_EQ(f.r.fdi.safe_entries, 0u);
  EXPECT_EQ(f.r.fdi.reacquisitions, 1u) << "the stale prediction, not the sensor, is widened";
  EXPECT_EQ(f.r.fdi.recoveries, 1u);
  EXPECT_LT(f.deviation_deg, 2.0);
  EXPECT_NEAR(rad_to_deg(f.r.theta_true.back()), -14.08, 0.01);
}

TEST(FdiOnThePlant, ADropoutThatDoesNotEndCoastsUntilSigmaPassesTheBoundThenSafe) {
  // With the default tuning the coasting filter's sigma(theta2) grows slowly on this path
  // (0.02 deg after 50 minutes, 0.08 deg after 19 h): the default bound (0.05 deg) is passed
  // within the 30 h run.
  LoopConfig c;
  c.p = fig6_params();
  c.duration_s = 30 * 3600.0;
  c.inject = [](plant::Plant& pl, double t) {
    if (t == kOnset) pl.set_sensor_fault(plant::SensorFault::Dropout, 0.0, 0.0);
  };
  const LoopRecord r = run_loop(c);
  const long safe = testing::first_index(r, static_cast<long>(kOnset), [&](long i) {
    return r.decision[i] == FdiDecision::Safe;
  });
  ASSERT_GE(safe, 0) << "sigma(theta2) never passed the bound";
  const double bound = c.p.estimator.fdi_coast_sigma_theta_rad;
  EXPECT_GT(r.sigma_theta[safe], bound);
  EXPECT_LE(r.sigma_theta[safe - 1], bound);
  for (long i = static_cast<long>(kOnset) + 3; i < safe; ++i) {
    ASSERT_EQ(r.decision[i], FdiDecision::Coast) << "at t = " << r.t_s[i];
  }
  for (size_t i = static_cast<size_t>(safe); i < r.t_s.size(); ++i) {
    ASSERT_EQ(r.decision[i], FdiDecision::Safe);
  }
  std::printf("endless dropout from %.0f s: coasted %.0f s (%.2f h), SAFE when sigma(theta) "
              "reached %.3f deg; true error of the estimate then %.3f deg\n",
              kOnset, r.t_s[safe] - kOnset - 3.0, (r.t_s[safe] - kOnset) / 3600.0,
              rad_to_deg(r.sigma_theta[safe]), rad_to_deg(r.theta_err[safe]));
}

TEST(FdiOnThePlant, RecoveryNeverJumpsTheEstimate) {
  // After the 50-minute dropout the first used samples correct the estimate by K nu, within
  // the gate: no step of the estimate departs from the truth's motion by more than a few sigma.
  const FaultRun f = run_fault(with_sensor_fault(plant::SensorFault::Dropout, 0.0), "dropout (jumps)");
  double worst = 0.0;
  for (size_t i = static_cast<size_t>(kClear); i + 1 < f.r.t_s.size() && i < static_cast<size_t>(kClear) + 300; ++i) {
    const double d_hat = wrap_angle_rad(f.r.theta_hat[i + 1] - f.r.theta_hat[i]);
    const double d_true = wrap_angle_rad(f.r.theta_true[i + 1] - f.r.theta_true[i]);
    worst = std::fmax(worst, std::fabs(d_hat - d_true));
  }
  std::printf("recovery: largest one-step correction %.6f deg\n", rad_to_deg(worst));
  EXPECT_LT(rad_to_deg(worst), 0.05);
}

}  // namespace
}  // namespace tether::fw
