#include "firmware/fdi.hpp"

#include <algorithm>
#include <cmath>

namespace tether::fw {

const char* to_string(SensorHealth h) {
  switch (h) {
    case SensorHealth::Trusted: return "trusted";
    case SensorHealth::Suspect: return "suspect";
    case SensorHealth::Isolated: return "isolated";
  }
  return "?";
}

const char* to_string(FdiDecision d) {
  switch (d) {
    case FdiDecision::Estimate: return "estimate";
    case FdiDecision::Coast: return "coast";
    case FdiDecision::Safe: return "safe";
  }
  return "?";
}

const char* to_string(FdiCause c) {
  switch (c) {
    case FdiCause::None: return "none";
    case FdiCause::Inconsistent: return "inconsistent";
    case FdiCause::Missing: return "missing";
  }
  return "?";
}

FaultMonitor::FaultMonitor(const EstimatorParams& tuning)
    : persist_(std::max<uint32_t>(1, tuning.fdi_persist_samples)),
      recover_(std::max<uint32_t>(1, tuning.fdi_recover_samples)),
      coast_sigma_(tuning.fdi_coast_sigma_theta_rad),
      step_coast_sigma_(tuning.fdi_coast_sigma_theta_rad) {}

double FaultMonitor::safe_sigma() const {
  return converged_ ? step_coast_sigma_ : sigma_at_isolation_ + step_coast_sigma_;
}

FdiOutput FaultMonitor::step(const InnovationTest& test, double sigma_theta_rad) {
  return step(test, sigma_theta_rad, coast_sigma_);
}

FdiOutput FaultMonitor::step(const InnovationTest& test, double sigma_theta_rad,
                             double coast_sigma_rad) {
  ++c_.steps;
  FdiOutput out;
  step_coast_sigma_ =
      std::isfinite(coast_sigma_rad) && coast_sigma_rad > 0.0 ? coast_sigma_rad : coast_sigma_;
  if (sigma_theta_rad <= step_coast_sigma_) converged_ = true;
  const bool isolated_before = health_ == SensorHealth::Isolated;
  bool consistent = test.consistent;
  if (isolated_before && cause_ == FdiCause::Missing && !reacquired_ && test.dof > 0 &&
      !consistent) {
    out.reacquire = true;  // the caller widens P until this sample is consistent
    reacquired_ = true;
    consistent = true;
    ++c_.reacquisitions;
  }
  if (test.dof == 0) {
    missing_ = missing_ < UINT32_MAX ? missing_ + 1 : missing_;
  } else {
    missing_ = 0;
    if (consistent) {
      bad_ = 0;
      if (isolated_before) ++good_;
    } else {
      bad_ = bad_ < UINT32_MAX ? bad_ + 1 : bad_;
      good_ = 0;
    }
  }
  if (isolated_before) {
    if (good_ >= recover_) {
      health_ = SensorHealth::Trusted;
      cause_ = FdiCause::None;
      good_ = 0;
      out.recovered_now = true;
      ++c_.recoveries;
    }
  } else if (bad_ >= persist_ || missing_ >= persist_) {
    health_ = SensorHealth::Isolated;
    cause_ = bad_ >= persist_ ? FdiCause::Inconsistent : FdiCause::Missing;
    good_ = 0;
    reacquired_ = false;
    sigma_at_isolation_ = sigma_theta_rad;
    out.isolated_now = true;
    ++c_.isolations;
  } else {
    health_ = (bad_ > 0 || missing_ > 0) ? SensorHealth::Suspect : SensorHealth::Trusted;
  }
  // A sample is used only by a sensor that was not isolated in this period (the one that ends
  // an isolation is the last test of the recovery count, not yet used).
  out.use_sample = !isolated_before && health_ != SensorHealth::Isolated && test.consistent;
  if (health_ != SensorHealth::Isolated) {
    decision_ = FdiDecision::Estimate;
  } else if (decision_ == FdiDecision::Safe || (good_ == 0 && !(sigma_theta_rad <= safe_sigma()))) {
    if (decision_ != FdiDecision::Safe) ++c_.safe_entries;
    decision_ = FdiDecision::Safe;
  } else {
    decision_ = FdiDecision::Coast;
  }
  if (decision_ == FdiDecision::Coast && !converged_) ++c_.startup_coast_steps;
  if (decision_ == FdiDecision::Coast) ++c_.coast_steps;
  if (decision_ == FdiDecision::Safe) ++c_.safe_steps;
  out.health = health_;
  out.decision = decision_;
  out.cause = cause_;
  out.bad_streak = bad_;
  out.missing_streak = missing_;
  out.good_streak = good_;
  return out;
}

}  // namespace tether::fw
