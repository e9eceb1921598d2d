#include "firmware/lockstep.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace tether::fw {

bool LockstepDriver::step_of(double sample_time_s, uint32_t& k) const {
  const double x = sample_time_s / cfg_.dt_s;
  if (!(std::isfinite(x) && x >= 0.0 && x < 4294967295.0)) return false;
  k = static_cast<uint32_t>(std::llround(x));
  return true;
}

bool LockstepDriver::grace_running(const LockstepEvidence& ev) const {
  // After a re-publication request, only the plant's answer restarts the grace.
  return ev.reached_next && (republish_requests_ == 0 || ev.last_part_ns >= t0_ns_);
}

int64_t LockstepDriver::grace_end_ns(const LockstepEvidence& ev) const {
  return std::max({ev.reached_since_ns, ev.last_part_ns, t0_ns_}) + kNoSampleGraceNs;
}

LockstepDriver::LockstepDriver(const LockstepConfig& cfg, int64_t now_ns)
    : cfg_(cfg), t0_ns_(now_ns), last_idle_ns_(now_ns) {}

LockstepActions LockstepDriver::poll(int64_t now_ns, const LockstepEvidence& ev) {
  LockstepActions a;
  if (phase_ == Phase::Stopped || phase_ == Phase::Cycle) return a;
  if (ev.sample_pending) {
    phase_ = Phase::Cycle;
    a.run_cycle = true;
    return a;
  }
  if (phase_ == Phase::AwaitNext) {
    if (grace_running(ev) && now_ns >= grace_end_ns(ev)) {
      // The plant stepped but the sample is incomplete: ask for its re-publication (recovers
      // lost frames) a few times before stepping on without it.
      if (++republish_requests_ <= kRepublishTries) {
        ++step_resends_;
        t0_ns_ = now_ns;
        a.send_step = true;
        return a;
      }
      ++steps_without_sample_;
      ++k_;
      phase_ = Phase::Cycle;
      a.run_cycle = true;
      return a;
    }
    if (now_ns - t0_ns_ >= cfg_.resend_after_ns) {
      t0_ns_ = now_ns;
      a.send_step = true;
      uint32_t j = 0;
      // Forward only (serial arithmetic): a newest sample behind k is an old one (the last
      // valid sample before invalid readings), not where the plant is.
      if (++timeouts_ > kResyncAfterTimeouts && ev.newest_valid && step_of(ev.newest_time_s, j) &&
          j - k_ - 2u < 0x80000000u) {
        k_ = j;  // the plant's step, from its own sample
        timeouts_ = 0;
        republish_requests_ = 0;
        ++step_resyncs_;
      } else {
        ++step_resends_;
      }
    }
  }
  if (now_ns - last_idle_ns_ >= kIdleCyclePeriodNs) {  // keep the mode logic alive
    last_idle_ns_ = now_ns;
    ++idle_cycles_;
    a.idle_cycle = true;
  }
  return a;
}

int64_t LockstepDriver::wait_ns(int64_t now_ns, const LockstepEvidence& ev) const {
  if (phase_ == Phase::Cycle) return 0;
  if (phase_ != Phase::AwaitNext) return kPollWaitNs;
  int64_t at = std::min(t0_ns_ + cfg_.resend_after_ns, last_idle_ns_ + kIdleCyclePeriodNs);
  if (grace_running(ev)) at = std::min(at, grace_end_ns(ev));
  return std::clamp<int64_t>(at - now_ns, 0, kMaxWaitNs);
}

LockstepDriver::AfterCycle LockstepDriver::cycle_done(int64_t now_ns, bool has_sample,
                                                      double sample_time_s) {
  assert(phase_ == Phase::Cycle && "cycle_done() without a run_cycle from poll()");
  uint32_t k = 0;
  if (has_sample && step_of(sample_time_s, k)) {
    k_ = k;
    have_sample_ = true;
    last_sample_time_s_ = sample_time_s;
  }
  const bool duration = cfg_.duration_s > 0 &&
                        ((have_sample_ && last_sample_time_s_ >= cfg_.duration_s - 1e-9) ||
                         static_cast<double>(k_) * cfg_.dt_s >= cfg_.duration_s - 1e-9);
  if (duration) {
    phase_ = Phase::Stopped;
    return AfterCycle::Stop;
  }
  phase_ = Phase::AwaitNext;
  t0_ns_ = now_ns;
  last_idle_ns_ = now_ns;
  republish_requests_ = 0;
  timeouts_ = 0;
  return AfterCycle::SendStep;
}

bool StatusPacer::due(int64_t now_ns, Mode mode, uint16_t fault_flags) {
  const bool d = !lockstep_ || !sent_any_ || now_ns - last_sent_ns_ >= kLockstepPeriodNs ||
                 mode != prev_mode_ || fault_flags != prev_flags_;
  if (d) {
    sent_any_ = true;
    last_sent_ns_ = now_ns;
  }
  prev_mode_ = mode;
  prev_flags_ = fault_flags;
  return d;
}

}  // namespace tether::fw
