// tether-cmd: the operator tool. Sends OperatorCommand (and OperatorLaw) frames to tether-fw and
// prints the controller's status, decoded from its three status frames (0x300/0x301/0x302,
// paired by cycle_counter), the newest estimate frame (ControllerEstimate 0x303, sent with them)
// and its heartbeat (0x710).
//
//   tether-cmd --bus SPEC status [--follow] [--json] [--interval-s S] [--timeout-s T]
//   tether-cmd --bus SPEC target DEG          [--timeout-s T]
//   tether-cmd --bus SPEC mode hold|maneuver|standby|safe [--timeout-s T]
//   tether-cmd --bus SPEC gains --wn W --zeta Z
//   tether-cmd --bus SPEC law mintime|eq13 [--target DEG] [--timeout-s T]
//
// target/mode are confirmed from the status frames (target within 2e-6 rad, mode equal); the
// command is re-sent every 0.5 s until confirmed or --timeout-s (default 3 s wall) passes:
// exit 0 when confirmed, 1 otherwise (rejected by the controller's validation, pending because
// the controller is in BOOT or in SAFE with a fault, or no controller on the bus). Gains are not
// echoed by the status frames: `gains` sends the command three times (0.2 s apart) and exits 0
// once a status frame shows the controller is alive. `law` sends OperatorLaw (with --target:
// the law and the new target at once) and is confirmed like target/mode by the status frame's
// law bit (and target); the controller refuses a law change alone during a maneuver
// (firmware/controller.hpp), which shows as "not confirmed", exit 1.
// Bad input (an unknown law, a bad number): one line on stderr, exit 2.
// Every error is one line "tether-cmd: error: ...". The frames go through the codec's
// can::Sender / can::Receiver and can::ReportAssembler; the bus through a can::BusPump.
// status --json prints one JSON object per line (common/json.hpp), keys: mode, target_deg,
// res_u_cmd_ohm, res_u_unclamped_ohm, saturation, fault_flags, faults, cycle_slips,
// worst_exec_us, uptime_s, heartbeat_seen, law, and from ControllerEstimate: estimator_state
// (off, estimating, coasting, failed_safe; "none" before the first estimate frame),
// theta_hat_deg, sigma_theta_deg, bias_hat_deg, res_i_hat_ohm. Mode, saturation and estimator
// state names are can::to_string's.
#pragma once

#include <linux/can.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>

#include "can/codec/assembler.hpp"
#include "can/codec/endpoint.hpp"
#include "can/codec/messages.hpp"
#include "common/json.hpp"
#include "firmware/controller.hpp"

namespace tether::fw {

struct StatusView {
  Mode mode = Mode::Boot;
  double target_rad = 0;
  Saturation saturation = Saturation::None;
  uint16_t fault_flags = 0;
  uint8_t cycle = 0;
  double res_u_cmd_ohm = 0;
  double res_u_unclamped_ohm = 0;
  uint32_t cycle_slips = 0;
  uint32_t worst_exec_us = 0;
  uint8_t law = 0;  // 0 eq13, 1 mintime
  bool heartbeat_seen = false;
  uint32_t uptime_s = 0;
  can::NodeState state = can::NodeState::BootUp;
  bool estimate_seen = false;  // a ControllerEstimate frame was accepted (the newest is kept)
  can::ControllerEstimate estimate{};
};

// Joins the three controller status frames by cycle counter (can::ReportAssembler) and keeps
// the controller heartbeat (0x710) and estimate (0x303). handle() returns true when the frame
// completed a status (then `out` holds it, with the newest heartbeat's and estimate's fields),
// or when it is an estimate that follows a completed status (then `out` is that status with
// this estimate: the estimate frame is not paired by a counter, and arbitration sends 0x303
// after 0x300-0x302). Other frames are ignored.
class StatusListener {
 public:
  bool handle(const ::can_frame& f, StatusView& out);
  uint64_t rejected() const { return rejected_; }  // status/heartbeat frames the codec rejected

 private:
  can::Receiver rx_;
  can::ReportAssembler join_;
  StatusView hb_{};
  StatusView last_{};
  bool have_last_ = false;
  uint64_t rejected_ = 0;
};

// One text line (without newline) or one JSON object describing a status.
std::string format_status_text(const StatusView& s);
Json status_json(const StatusView& s);

// Whole tool; returns the exit code. `stop` ends --follow (SIGINT).
int run_cmd(int argc, const char* const* argv, const std::atomic<bool>& stop, std::FILE* out,
            std::FILE* err);

}  // namespace tether::fw
