// tether-fw application: command line, wiring of bus, clock, logging and telemetry around the
// pure Controller, and the two timing modes of RIG.md. main() is only parse + signals + run.
//
// Real time: a RateLoop of period controller.period_s / time_scale wall seconds (absolute
//   deadlines on CLOCK_MONOTONIC). Each cycle: drain the bus, apply operator commands, take
//   the newest complete sensor sample, Controller::step(in, (1 + slips) * period_s), send the
//   setpoint (if any), the three status frames, and the heartbeat once per wall second.
// Lockstep: the controller drives. With sample k in hand: step, send setpoint then SimStep(k),
//   wait for sample k+1 (bounded wall wait, SimStep(k) re-sent on timeout and counted). If the
//   plant shows it reached k+1 (a sensor part or its telemetry counter) but no complete valid
//   sample arrives within 10 ms wall, SimStep(k) is re-sent (the plant re-publishes k+1: lost
//   frames recovered) twice; if still none (sensor dropout, NaN readings) the cycle runs without
//   a sample (the controller detects stale/invalid) and stepping goes on from k+1. While
//   waiting it keeps heartbeats going and, once per wall second without progress, runs a
//   zero-length control cycle (dt = 0) so that heartbeat loss still drives it to SAFE.
// --state-file FILE (firmware/state_file.hpp): when FILE exists its target, gains and mode
// replace --target/--wn/--zeta/--mode (a restarted controller resumes the operator's maneuver);
// it is rewritten (atomically, off the loop thread) after every accepted operator command.
// Both stop on SIGINT/SIGTERM or when the sample time reaches --duration-s, then drain the
// telemetry ring, print one summary line on stdout and write the --json-summary object.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "common/params.hpp"
#include "firmware/controller.hpp"

namespace tether::fw {

struct FwOptions {
  std::string bus = "vcan0";
  bool lockstep = false;
  double time_scale = 1.0;
  ModeRequest mode = ModeRequest::Standby;
  double duration_s = 0.0;  // 0: until a signal
  std::string csv;
  std::string json_summary;
  std::string state_file;       // --state-file: restored at start when present, kept up to date
  bool state_restored = false;
  bool rt = false;
  int rt_priority = 80;
  double step_timeout_s = 0.1;       // lockstep: wall wait before re-sending SimStep
  double heartbeat_timeout_s = 3.5;  // wall
  std::string log_level = "info";
  SafetyParams limits;
  Params params;  // defaults, then --config, --set, then --target/--wn/--zeta
};

struct ParseResult {
  bool run = false;      // true: go on and run
  int exit_code = 0;     // when !run
  std::string message;   // one line error, or the help text
};

// Parses and validates everything (ranges, target feasibility and stability, gains, files
// named by --config). Never throws.
ParseResult parse_fw_args(int argc, const char* const* argv, FwOptions& out);

// SIGINT/SIGTERM set *flag (no SA_RESTART, so sleeps return EINTR).
void install_stop_signals(std::atomic<bool>* flag);

// Runs until stop, duration or a fatal error. Returns the process exit code (0 ok, 1 error).
int run_fw(const FwOptions& o, const std::atomic<bool>& stop);

}  // namespace tether::fw
