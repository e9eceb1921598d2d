// Reporter: what tether-fw tells its operator about the run, kept out of the control loop's
// logic and testable without a clock (every call takes wall time now_ns) or a file (rows are
// returned; log lines go to the spdlog logger given, any sink).
//
//  - cycle(): per control cycle. Remembers the newest ACCEPTED sample (last_sample(): one the
//    controller used, ControllerOutput::sample_used; a sample it rejected, e.g. a forged
//    far-future time or an invalid reading, is counted in samples_not_reported() and shows
//    neither in the CSV rows' t_s/sample/theta/rate nor in the summary's final time and angle),
//    the range of the commanded Res_u (valid, not open circuit), and returns the telemetry CSV
//    row. Logs, each
//    through a Throttle (counted; at most one line per interval, the line summarising how many
//    events the interval had):
//      mode changes (info, 1 s), sensor E2E rejections (warn, 5 s), actuator mismatch
//      (kFaultActuator, warn, 5 s), foreign high-priority frames (warn, 5 s);
//    and a progress line (info) every kProgressPeriodNs.
//  - operator_request(): the outcome of one operator command (info when accepted, warn when
//    rejected; 1 s throttle).
//  - StallWatch: the loop's own stalls (a gap between two iterations longer than the limit).
// Mode and saturation names are the wire names (can::to_string, firmware/wire_map.hpp).
#pragma once

#include <spdlog/logger.h>

#include <array>
#include <cstdint>

#include "firmware/controller.hpp"
#include "firmware/telemetry.hpp"

namespace tether::fw {

// Counts events and lets one through per interval (wall ns).
class Throttle {
 public:
  explicit Throttle(int64_t interval_ns) : interval_ns_(interval_ns) {}
  // Counts one event; true when it may be logged now.
  bool hit(int64_t now_ns);
  // Events since the last take_since() (the interval's summary), and resets it.
  uint64_t take_since();
  uint64_t count() const { return count_; }

 private:
  int64_t interval_ns_;
  int64_t last_ns_ = 0;
  bool logged_ = false;
  uint64_t count_ = 0, since_ = 0;
};

class Reporter {
 public:
  static constexpr int64_t kProgressPeriodNs = 10'000'000'000;

  Reporter(spdlog::logger& log, int64_t start_ns);

  TelemetryRow cycle(const SensedInput& in, const ControllerOutput& out, const ControllerCounters& cc,
                     uint64_t cycle_slips, int64_t exec_ns, int64_t now_ns);
  void operator_request(const OperatorRequest& r, RequestResult res, Mode mode_after,
                        double target_rad_after, uint64_t rejected_so_far, int64_t now_ns);

  bool have_sample() const { return have_sample_; }
  const SensedInput& last_sample() const { return last_sample_; }  // valid when have_sample()
  uint64_t samples_not_reported() const { return samples_not_reported_; }  // rejected by the controller
  double last_sample_time_s() const { return have_sample_ ? last_sample_.sample_time_s : 0.0; }
  double last_theta_rad() const { return have_sample_ ? last_sample_.x.theta_rad : 0.0; }
  uint16_t setpoint_counter() const {  // the sample a setpoint was computed from (0: none yet)
    return static_cast<uint16_t>(have_sample_ ? last_sample_.sample_counter : 0);
  }
  // Range of the commanded Res_u; 0 when none was commanded.
  double min_cmd_ohm() const;
  double max_cmd_ohm() const;
  uint64_t requests(RequestResult r) const { return op_by_result_[static_cast<size_t>(r)]; }

 private:
  spdlog::logger& log_;
  int64_t next_progress_ns_;
  SensedInput last_sample_{};
  bool have_sample_ = false;
  uint64_t samples_not_reported_ = 0;
  bool have_cmd_ = false;
  double min_cmd_ohm_ = 0, max_cmd_ohm_ = 0;
  Mode last_mode_ = Mode::Boot;
  Throttle mode_log_, e2e_log_, op_log_, act_log_, foreign_log_;
  std::array<uint64_t, static_cast<size_t>(RequestResult::LawInManeuver) + 1> op_by_result_{};  // by RequestResult
};

// The loop never blocks longer than one period (real time) or a few ms (lockstep), so a longer
// gap between two iterations means the process itself did not run (stopped, swapped, starved).
class StallWatch {
 public:
  StallWatch(spdlog::logger& log, int64_t limit_ns) : log_(log), limit_ns_(limit_ns) {}
  void set_limit(int64_t limit_ns) { limit_ns_ = limit_ns; }
  // One loop iteration at now_ns; logs a stall.
  void tick(int64_t now_ns);
  // A stall since the last take_pending() (SensedInput::stalled of the next cycle).
  bool take_pending();
  uint64_t stalls() const { return stalls_; }
  int64_t longest_ns() const { return longest_ns_; }

 private:
  spdlog::logger& log_;
  int64_t limit_ns_;
  int64_t last_tick_ns_ = 0;
  bool pending_ = false;
  uint64_t stalls_ = 0;
  int64_t longest_ns_ = 0;
};

}  // namespace tether::fw
