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
  if (sim_time_s_ && st.sim_time_s <= *sim_time_s_) return Seen::NotNewer;
  sim_time_s_ = st.sim_time_s;
  return Seen::Newer;
}

std::string format_sim_time(std::optional<double> t_s) {
  if (!t_s) return "unknown";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.3f", *t_s);
  return buf;
}

}  // namespace tether::can::gw
