// Model-based fault detection and isolation on the estimator's innovations
// (firmware/estimator.hpp). Pure: no clock, no I/O, no heap; one step() per sample period.
//
// Per sample the caller hands in the innovation test of that period's sample against the
// prediction (Estimator::test: NIS against the chi-square gate for its dof; dof = 0 when no sample
// or only NaN components arrived) and the predicted 1-sigma of theta2. The monitor says whether
// the sample may be used (Estimator::update) and what the controller is to do:
//
//   health     Trusted   samples are used (each still passes the estimator's gate);
//              Suspect   the last samples were gated or missing, fewer than
//                        fdi_persist_samples in a row: this one is not used, the estimator
//                        predicts only; still "estimating";
//              Isolated  fdi_persist_samples consecutive samples were gated (cause
//                        Inconsistent) or missing (cause Missing): no sample is used.
//   decision   Estimate  health is Trusted or Suspect: the law acts on the estimate;
//              Coast     Isolated while sigma(theta2) <= the coast bound (fdi_coast_sigma_theta_rad,
//                        or the step's bound the caller hands in: the controller's bound per
//                        law, firmware/controller.hpp): keep flying
//                        the maneuver on the prediction (open loop on the estimate);
//              Safe      Isolated, no consistent sample in the recovery count (good_streak 0:
//                        coasting blind) and sigma(theta2) rose above the bound: fall back to
//                        SAFE. While returning samples agree with the prediction (the recovery
//                        count runs, e.g. after a re-acquisition widened P past the bound) the
//                        decision stays Coast.
//                        Start-up rule: until sigma(theta2) has first been <= the bound
//                        (converged(); after the filter starts, theta2 and the bias are
//                        told apart only by the motion, which takes thousands of seconds:
//                        0.058 deg at 5000 s on the Fig. 6 path) sigma is no reason for
//                        SAFE by itself: an isolation then coasts until sigma(theta2) has
//                        grown by the bound above its value at the isolation (safe_sigma()
//                        = sigma at isolation + bound; after convergence: the bound).
//                        Latched until the sensor is trusted again (the covariance can shrink
//                        again in predict only near a stable equilibrium; that is no reason to
//                        leave SAFE).
//   Recovery   while Isolated every sample is still tested against the prediction (not used);
//              after fdi_recover_samples consecutive consistent samples the sensor is Trusted
//              again, and the next samples are used through the normal Kalman update: the
//              estimate is corrected by K nu, never reset to the sample (each correction is
//              bounded by the gate: |nu| <= sqrt(bound) sigma_nu). A gated sample resets the
//              count; a missing one neither counts nor resets it.
//   Re-acquisition  after an isolation for Missing samples (dropout, frozen plant: the sensor
//              was never found inconsistent), the first returning sample that is gated makes
//              the monitor ask for Estimator::reacquire (reacquire = true; once per isolation):
//              the prediction is what went stale (a stopped plant did not apply the commands the
//              estimator propagated), so its covariance is widened until that sample is
//              consistent, and the recovery count proceeds as above. Not covered: a sensor that
//              returns from an outage already faulty (say biased) is then accepted.
//
// Detection latencies, at the defaults (persist 3, recover 30, gate probability 1e-4: NIS bound
// 18.42 for 2 components, sensor noise 1e-4 rad / 1e-7 rad/s, period 1 s), N = persist; "N
// samples" = isolated on the N-th faulty sample, N - 1 periods after the first. Measured on the
// Fig. 6 maneuver with the fault at 10000 s (tests/firmware/fdi_test.cpp): bias step 10 deg,
// stuck at a value, noise burst 0.2 rad, out of range, dropout: isolated 2 s after the onset;
// hold: 7 s; frozen plant: 2 s; trusted again 29 s after the first clean sample.
//   bias step b           gated from its first sample when |b| > sqrt(18.42) sigma_nu(theta)
//                         (~4.3e-4 rad = 0.025 deg at steady state): isolated after N samples
//                         (3 s). Smaller steps pass the gate and are absorbed by the bias
//                         state (bias_walk) instead: a small slow error, not a fault.
//   stuck at a value, rate 0   gated at once when the true rate exceeds sqrt(18.42) sigma_nu(rate)
//                         (~4.5e-7 rad/s; the Fig. 6 maneuver moves at up to 7.6e-5 rad/s) or
//                         the value is off the prediction: N samples. A tether at rest at that
//                         value cannot show it (undetectable, and harmless).
//   hold (frozen at the last reading)  the rate innovation stays ~0; the angle innovation grows
//                         by |rate| dt per sample: gated after about 4.3 sigma_nu(theta) /
//                         (|rate| dt) samples, isolated N later (at 7e-5 rad/s: ~6 + 3 s).
//   noise burst sigma_b   a sample passes the gate with probability ~ 2 * 4.3 sigma_nu / (sqrt(2 pi)
//                         sigma_b) (0.002 for 0.2 rad): isolated after N samples (3 s),
//                         and no recovery during the burst (30 consistent in a row).
//   dropout, NaN, frozen plant (no new samples)  missing: Suspect at once, Isolated after N
//                         samples (3 s); coasting until sigma(theta2) exceeds the bound.
//   coast -> SAFE         when sigma(theta2) passes fdi_coast_sigma_theta_rad (1 deg): with the
//                         default process noise, hours on the Fig. 6 path (measured in
//                         tests/firmware/fdi_test.cpp).
//   recovery              fdi_recover_samples consistent samples after the fault clears (30 s).
#pragma once

#include <cstdint>

#include "common/params.hpp"
#include "firmware/estimator.hpp"

namespace tether::fw {

enum class SensorHealth : uint8_t { Trusted, Suspect, Isolated };
enum class FdiDecision : uint8_t { Estimate, Coast, Safe };
enum class FdiCause : uint8_t { None, Inconsistent, Missing };
const char* to_string(SensorHealth h);  // "trusted", "suspect", "isolated"
const char* to_string(FdiDecision d);   // "estimate", "coast", "safe"
const char* to_string(FdiCause c);      // "none", "inconsistent", "missing"

struct FdiOutput {
  bool use_sample = false;  // apply this sample (Estimator::update)
  SensorHealth health = SensorHealth::Trusted;
  FdiDecision decision = FdiDecision::Estimate;
  FdiCause cause = FdiCause::None;  // why isolated (None unless Isolated)
  bool isolated_now = false;        // this step isolated the sensor
  bool recovered_now = false;       // this step trusted it again
  bool reacquire = false;           // call Estimator::reacquire(z) before anything else
  uint32_t bad_streak = 0;          // consecutive gated samples
  uint32_t missing_streak = 0;      // consecutive periods without a sample
  uint32_t good_streak = 0;         // consecutive consistent samples while Isolated
};

struct FdiCounters {
  uint64_t steps = 0;
  uint64_t isolations = 0;      // Isolated entries
  uint64_t recoveries = 0;      // Isolated -> Trusted
  uint64_t safe_entries = 0;    // Coast -> Safe
  uint64_t coast_steps = 0;
  uint64_t safe_steps = 0;
  uint64_t reacquisitions = 0;
  uint64_t startup_coast_steps = 0;  // Coast steps before sigma(theta2) first met the bound
};

class FaultMonitor {
 public:
  // `tuning` must pass validate() (persist and recover >= 1).
  explicit FaultMonitor(const EstimatorParams& tuning);
  FdiOutput step(const InnovationTest& test, double sigma_theta_rad);
  // The same with this step's coast bound (the controller's law-dependent bound,
  // firmware/controller.hpp "Coast bound per law"); finite and > 0, else the tuning's is used.
  FdiOutput step(const InnovationTest& test, double sigma_theta_rad, double coast_sigma_rad);

  SensorHealth health() const { return health_; }
  FdiDecision decision() const { return decision_; }
  const FdiCounters& counters() const { return c_; }
  // sigma(theta2) has been <= fdi_coast_sigma_theta_rad at some step (see the start-up rule).
  bool converged() const { return converged_; }
  // The sigma(theta2) above which a blind coast ends in SAFE (the start-up rule above).
  double safe_sigma() const;

 private:
  uint32_t persist_;
  uint32_t recover_;
  double coast_sigma_;        // the tuning's bound
  double step_coast_sigma_;   // this step's bound
  SensorHealth health_ = SensorHealth::Trusted;
  FdiDecision decision_ = FdiDecision::Estimate;
  FdiCause cause_ = FdiCause::None;
  uint32_t bad_ = 0, missing_ = 0, good_ = 0;
  bool reacquired_ = false;  // this isolation has asked for a re-acquisition
  bool converged_ = false;
  double sigma_at_isolation_ = 0.0;
  FdiCounters c_{};
};

}  // namespace tether::fw
