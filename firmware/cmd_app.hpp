// tether-cmd: the operator tool. Sends OperatorCommand frames to tether-fw and prints the
// controller's status, decoded from its three status frames (0x300/0x301/0x302, paired by
// cycle_counter) and its heartbeat (0x710).
//
//   tether-cmd --bus SPEC status [--follow] [--json] [--interval-s S] [--timeout-s T]
//   tether-cmd --bus SPEC target DEG          [--timeout-s T]
//   tether-cmd --bus SPEC mode hold|maneuver|standby|safe [--timeout-s T]
//   tether-cmd --bus SPEC gains --wn W --zeta Z
//
// target/mode are confirmed from the status frames (target within 2e-6 rad, mode equal); the
// command is re-sent every 0.5 s until confirmed or --timeout-s (default 3 s wall) passes:
// exit 0 when confirmed, 1 otherwise (rejected by the controller's validation, pending because
// the controller is in BOOT or in SAFE with a fault, or no controller on the bus). Gains are not
// echoed by the status frames: `gains` sends the command three times (0.2 s apart) and exits 0
// once a status frame shows the controller is alive. Bad input: one line on stderr, exit 2.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>

#include "can/codec/messages.hpp"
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
  bool heartbeat_seen = false;
  uint32_t uptime_s = 0;
  can::NodeState state = can::NodeState::BootUp;
};

// Pairs the three controller status frames by cycle counter. handle() returns true when the
// frame completed a status (then `out` holds it).
class StatusListener {
 public:
  bool handle(const ::can_frame& f, StatusView& out);
  uint64_t rejected() const { return rejected_; }

 private:
  can::E2EReceiverState rx_st_, rx_res_, rx_loop_, rx_hb_;
  can::ControllerStatus st_{};
  can::ControllerResistance res_{};
  can::ControllerLoop loop_{};
  uint8_t have_ = 0;
  StatusView hb_{};
  uint64_t rejected_ = 0;
};

// One line (text) or one JSON object describing a status.
void format_status(const StatusView& s, bool json, char* buf, size_t size);

// Whole tool; returns the exit code. `stop` ends --follow (SIGINT).
int run_cmd(int argc, const char* const* argv, const std::atomic<bool>& stop, std::FILE* out,
            std::FILE* err);

}  // namespace tether::fw
