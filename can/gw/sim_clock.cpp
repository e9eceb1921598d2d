#include "can/gw/sim_clock.hpp"

#include <cstdio>

#include "can/codec/messages.hpp"

namespace tether::can::gw {

SimClock::Seen SimClock::observe(const ::can_frame& f) {
  if ((f.can_id & CAN_EFF_MASK) != frame_spec(FrameId::SensorTime).can_id) return Seen::Other;
  E2EReceiverState fresh;  // no history: any frame with a valid CRC and in-range fields counts
  SensorTime st;
  if (!tether::can::accepted(decode(f, fresh, st))) {
    ++rejected_;
    return Seen::Rejected;
  }
  ++accepted_;
  const double t = st.sim_time_s;
  const uint16_t k = st.sample_counter;
  if (!sim_time_s_) {
    sim_time_s_ = t;
    counter_ = k;
    return Seen::Newer;
  }
  if (t <= *sim_time_s_) return Seen::NotNewer;
  const double advance_s = t - *sim_time_s_;
  const uint32_t step = counter_step(counter_, k);
  // The bound: kMaxJumpSamples periods, plus half a millisecond for the signal's resolution.
  const auto within = [this](double dt_s) {
    return !period_s_ || dt_s <= kMaxJumpSamples * *period_s_ + 0.0005;
  };
  if (!within(advance_s)) {
    const bool confirms = candidate_ && t > candidate_->t_s && within(t - candidate_->t_s) &&
                          counter_step(candidate_->counter, k) != 0;
    if (!confirms) {
      candidate_ = Sample{t, k};
      ++suspect_;
      return Seen::Suspect;
    }
  } else if (step != 0) {
    period_s_ = advance_s / step;
  }
  candidate_.reset();
  sim_time_s_ = t;
  counter_ = k;
  return Seen::Newer;
}

uint32_t SimClock::counter_step(uint16_t a, uint16_t b) {
  const uint32_t d = static_cast<uint16_t>(b - a);
  return d >= 1 && d <= kMaxJumpSamples ? d : 0;
}

std::string format_sim_time(std::optional<double> t_s) {
  if (!t_s) return "unknown";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.3f", *t_s);
  return buf;
}

}  // namespace tether::can::gw
