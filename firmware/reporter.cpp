#include "firmware/reporter.hpp"

#include <algorithm>
#include <cmath>
#include <spdlog/fmt/fmt.h>

#include "common/physics.hpp"
#include "firmware/wire_map.hpp"

namespace tether::fw {

namespace {
constexpr int64_t kNsPerSecond = 1'000'000'000;

std::string in_the_last(uint64_t n, const char* what, const char* interval) {
  return n > 1 ? fmt::format(" [{} {} in the last {}]", n, what, interval) : std::string();
}
}  // namespace

bool Throttle::hit(int64_t now_ns) {
  ++count_;
  ++since_;
  if (logged_ && now_ns - last_ns_ < interval_ns_) return false;
  logged_ = true;
  last_ns_ = now_ns;
  return true;
}

uint64_t Throttle::take_since() {
  const uint64_t s = since_;
  since_ = 0;
  return s;
}

Reporter::Reporter(spdlog::logger& log, int64_t start_ns)
    : log_(log),
      next_progress_ns_(start_ns + kProgressPeriodNs),
      mode_log_(kNsPerSecond),
      e2e_log_(5 * kNsPerSecond),
      op_log_(kNsPerSecond),
      act_log_(5 * kNsPerSecond),
      foreign_log_(5 * kNsPerSecond) {}

double Reporter::min_cmd_ohm() const { return have_cmd_ ? min_cmd_ohm_ : 0.0; }
double Reporter::max_cmd_ohm() const { return have_cmd_ ? max_cmd_ohm_ : 0.0; }

TelemetryRow Reporter::cycle(const SensedInput& in, const ControllerOutput& out,
                             const ControllerCounters& cc, uint64_t cycle_slips, int64_t exec_ns,
                             int64_t now_ns) {
  if (in.has_sample && out.sample_used) {
    last_sample_ = in;
    have_sample_ = true;
  } else if (in.has_sample) {
    ++samples_not_reported_;
  }
  if (out.setpoint_valid && !out.command.open_circuit) {
    min_cmd_ohm_ = have_cmd_ ? std::fmin(min_cmd_ohm_, out.command.res_u_ohm) : out.command.res_u_ohm;
    max_cmd_ohm_ = have_cmd_ ? std::fmax(max_cmd_ohm_, out.command.res_u_ohm) : out.command.res_u_ohm;
    have_cmd_ = true;
  }
  TelemetryRow row{};
  row.t_s = last_sample_time_s();
  row.ctrl_time_s = out.time_s;
  row.sample = have_sample_ ? last_sample_.sample_counter : 0;
  row.theta_deg = have_sample_ ? rad_to_deg(last_sample_.x.theta_rad) : 0.0;
  row.rate_rad_s = have_sample_ ? last_sample_.x.rate_rad_s : 0.0;
  row.mode = out.mode;
  row.setpoint_valid = out.setpoint_valid;
  row.open_circuit = out.command.open_circuit;
  row.res_u_cmd_ohm = out.command.res_u_ohm;
  row.res_u_unclamped_ohm = out.res_u_unclamped_ohm;
  row.saturation = out.saturation;
  row.fault_flags = out.fault_flags;
  row.sample_used = out.sample_used;
  row.e2e_rejected = in.e2e_rejected;
  row.e2e_sequence = in.e2e_sequence;
  row.e2e_rejected_total = cc.e2e_rejected_frames;
  row.cycle_slips = cycle_slips;
  row.exec_ns = exec_ns;
  const can::ControllerEstimate est = to_estimate(out);
  row.est_state = est.state;
  row.theta_hat_deg = rad_to_deg(est.theta_hat_rad);
  row.sigma_theta_deg = rad_to_deg(est.sigma_theta_rad);
  row.bias_hat_deg = rad_to_deg(est.bias_hat_rad);
  row.res_i_hat_ohm = est.res_i_hat_ohm;
  row.law = out.law;

  if (out.mode != last_mode_ && mode_log_.hit(now_ns)) {
    const uint64_t n = mode_log_.take_since();
    log_.info("mode {} -> {} at t = {:.1f} s (faults 0x{:03x}){}", mode_name(last_mode_),
              mode_name(out.mode), out.time_s, out.fault_flags,
              in_the_last(n, "mode changes", "second"));
  }
  last_mode_ = out.mode;
  if ((in.e2e_rejected > 0 || in.e2e_sequence > 0) && e2e_log_.hit(now_ns)) {
    log_.warn("sensor frames rejected by E2E: {} cycles with rejections in the last interval; "
              "{} corrupt and {} repeated/out of sequence in total",
              e2e_log_.take_since(), cc.e2e_rejected_frames, cc.e2e_sequence_frames);
  }
  if ((out.fault_flags & kFaultActuator) != 0 && act_log_.hit(now_ns)) {
    log_.warn("actuator does not follow the setpoints: {} cycles flagged in the last interval "
              "(applied {:.2f} Ohm{}{}, commanded {:.2f} Ohm; {} of {} reports disagreed)",
              act_log_.take_since(), in.res_applied_ohm, in.open_circuit ? ", open circuit" : "",
              in.setpoint_lost ? ", plant reports setpoint lost" : "", out.command.res_u_ohm,
              cc.actuator_mismatches, cc.actuator_reports);
  }
  if (in.foreign_frames > 0 && foreign_log_.hit(now_ns)) {
    log_.warn("frames on undefined high-priority ids (below 0x100): {} cycles in the last "
              "interval, {} frames in total",
              foreign_log_.take_since(), cc.foreign_frames);
  }
  if (now_ns >= next_progress_ns_) {
    next_progress_ns_ = now_ns + kProgressPeriodNs;
    log_.info("t = {:.0f} s ({:.2f} h) theta = {:.3f} deg res_u = {:.2f} Ohm mode {} slips {}",
              last_sample_time_s(), last_sample_time_s() / 3600.0, rad_to_deg(last_theta_rad()),
              out.command.res_u_ohm, mode_name(out.mode), cycle_slips);
  }
  return row;
}

void Reporter::operator_request(const OperatorRequest& r, RequestResult res, Mode mode_after,
                                double target_rad_after, uint64_t rejected_so_far, int64_t now_ns) {
  ++op_by_result_[static_cast<size_t>(res)];
  if (!op_log_.hit(now_ns)) return;
  const uint64_t n = op_log_.take_since();
  if (res == RequestResult::Accepted) {
    const char* requested = r.mode == ModeRequest::None ? "none" : can::to_string(to_wire(r.mode));
    log_.info("operator: mode {} target {} gains {} -> {} (mode {}, target {:.3f} deg){}{}",
              requested != nullptr ? requested : "unknown", r.set_target ? "set" : "kept",
              r.set_gains ? "set" : "kept", to_string(res), mode_name(mode_after),
              rad_to_deg(target_rad_after), r.set_law ? fmt::format(", law {}", to_string(r.law)) : "",
              in_the_last(n, "commands", "second"));
  } else {
    log_.warn("operator command rejected: {} (rejected so far: {})", to_string(res), rejected_so_far);
  }
}

void StallWatch::tick(int64_t now_ns) {
  const int64_t gap = now_ns - last_tick_ns_;
  if (last_tick_ns_ != 0 && gap > limit_ns_) {
    pending_ = true;
    ++stalls_;
    longest_ns_ = std::max(longest_ns_, gap);
    log_.warn("controller process stalled for {:.3f} s of wall time (stall {})",
              static_cast<double>(gap) / 1e9, stalls_);
  }
  last_tick_ns_ = now_ns;
}

bool StallWatch::take_pending() {
  const bool p = pending_;
  pending_ = false;
  return p;
}

}  // namespace tether::fw
