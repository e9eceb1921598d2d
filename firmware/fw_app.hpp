// tether-fw application: command line, and the wiring of bus (can::BusPump), clock, logging,
// files and telemetry around the pure parts: Controller (firmware/controller.hpp), FwNode
// (frames in, outbox out), LockstepDriver (firmware/lockstep.hpp), Reporter
// (firmware/reporter.hpp). run_fw() is a read/update/write loop in one of two timing modes
// (docs/rig.md, README "Protocol between the processes"):
//
// Real time: a RateLoop of period controller.period_s / time_scale wall seconds (absolute
//   deadlines on CLOCK_MONOTONIC). Each cycle: receive every pending frame, apply operator
//   commands, take the newest complete sensor sample, Controller::step(in, (1 + slips) *
//   period_s), send the setpoint (if any), the three status frames, and the heartbeat once per
//   wall second.
// Lockstep: the controller drives, as LockstepDriver says (SimStep(k) after the cycle on sample
//   k, re-sent on timeout, re-publication requests for lost frames, stepping on without a
//   sample, zero-length cycles while waiting so that heartbeat loss still drives it to SAFE);
//   status frames at most every 10 ms wall or on a change (StatusPacer).
// --state-file FILE (firmware/state_file.hpp): when FILE exists its target, gains and mode
// replace --target/--wn/--zeta/--mode (a restarted controller resumes the operator's maneuver,
// MANEUVER only through the controller's gate; one restarted in auto SAFE starts in auto SAFE);
// it is rewritten (atomically, off the loop thread, retried with backoff when a write fails:
// summary key state_file_write_failures) after every accepted operator command and every auto
// SAFE entry or exit. A FILE that cannot be read or is corrupt (truncated, bad values) is not
// used: the controller starts in STANDBY with the command line's target and gains, and says
// why in one warning line; the file is then rewritten. A FILE that exists but is not a regular
// file (a directory) is a command-line error: it could never be written.
// Both stop on SIGINT/SIGTERM or when a sample time the controller ACCEPTED reaches
// --duration-s (finite, and not ahead of the controller's own clock beyond the time-jump limit:
// the plant's clock even when the reading was rejected; a forged far-future time, rejected as a
// time fault, advances nothing: neither the duration nor the lockstep step), then drain the
// telemetry ring, print one summary line on stdout and write the --json-summary object (one
// JSON line, common/json.hpp). Errors are one line "tether-fw: error: ..." (exit 2 for the
// command line, 1 at run time; write errors of the --csv telemetry, counted in the summary key
// telemetry_write_errors, also end with exit 1 and one error line). --lockstep refuses a
// controller.period_s that is not a whole number of milliseconds (the SimStep frame carries
// dt in 1 ms steps: the plant would step by another dt and the two would never agree).
// Configuration digest (common/config_digest.hpp): the plant sends a hash of each shared value
// (actuator.res_u_max_ohm, controller.period_s, sensor.period_s, plant.step_s, the timing mode)
// with every heartbeat. Once a complete digest differs from the controller's own values the
// run stops at once (summary reason "config") and tether-fw exits 2 with one line
// "tether-fw: error: configuration differs from the plant's: NAME (here VALUE, the plant's
// differs)". In lockstep no SimStep and no control cycle happen before the digest agreed (or
// 3 s of wall time passed without one: an older plant, warned about once and not checked); in
// real time the loop runs meanwhile and stops within one plant heartbeat of a mismatch.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "can/codec/secoc.hpp"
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
  bool state_auto_safe = false;  // restored: the controller was in auto SAFE (starts in it again)
  std::string state_warning;     // the file was unreadable or corrupt: why STANDBY (one line)
  bool rt = false;
  int rt_priority = 80;
  int cpu = -1;                      // --cpu N: the control loop thread pinned to CPU N
  // --slice-us: real time without --rt, the loop thread's EEVDF slice request (common/
  // realtime.hpp, step 5): short, so that its wake-up preempts a CPU-bound SCHED_OTHER task
  // (the plant keeps the default: the controller wakes above it). 0: the kernel's default.
  int64_t slice_us = 100;
  // --spin-us N: the loop's hybrid wake-up spin, wall us (firmware/rate_loop.hpp, plan_wake);
  // -1: not given (with --rt controller.rt_spin_us where the period allows, else 0). spin_ns:
  // the spin the loop uses (choose_spin_ns), set by parse_fw_args.
  int64_t spin_us = -1;
  int64_t spin_ns = 0;
  double step_timeout_s = 0.1;       // lockstep: wall wait before re-sending SimStep
  double heartbeat_timeout_s = 3.5;  // wall
  std::string log_level = "info";
  std::string key_file;          // --key-file: SecOC keys (can/codec/secoc.hpp); empty: none
  can::secoc::KeySet keys;       // loaded from key_file
  SafetyParams limits;
  Params params;  // defaults, then --config, --set, then --target/--wn/--zeta
};

struct ParseResult {
  bool run = false;      // true: go on and run
  int exit_code = 0;     // when !run
  std::string message;   // one line error ("tether-fw: error: ..."), or the help text
};

// Parses and validates everything (ranges, target feasibility and stability, gains, files
// named by --config). Never throws.
ParseResult parse_fw_args(int argc, const char* const* argv, FwOptions& out);

// SIGINT/SIGTERM set *flag (no SA_RESTART, so sleeps return EINTR).
void install_stop_signals(std::atomic<bool>* flag);

// Runs until stop, duration or a fatal error. Returns the process exit code (0 ok, 1 error).
int run_fw(const FwOptions& o, const std::atomic<bool>& stop);

// Real time: the plant's simulation clock, estimated from its samples. The plant's clock runs
// with the wall clock, plant_time = S (wall - wall0), and it publishes the sample of time t_k no
// earlier than wall0 + t_k / S, so every sample's receive time minus t_k / S bounds wall0 from
// above (a sample published late only loosely). The estimate is the least of those offsets over
// the last kWindow samples (the window forgets a restarted plant's clock; a sample time that
// goes back starts afresh); now_s() is S (wall - offset), never before the newest sample. Pure:
// the caller passes the wall times (CLOCK_REALTIME seconds, as the kernel's receive timestamps).
// Real time: how much later (wall time) than the cycle's PlantClock reading a setpoint can reach
// the plant: the cycle's execution and send (exec + send p99 ~0.2 ms on the rig host,
// scripts/bench-rig.sh), the bus's delivery, and PlantClock's own lag (the least receive latency
// of its window). SensedInput::plant_time_margin_s is this times the time scale.
inline constexpr int64_t kCommandArrivalMarginNs = 500'000;

class PlantClock {
 public:
  static constexpr int kWindow = 64;
  explicit PlantClock(double time_scale) : scale_(time_scale) {}
  void sample(double time_s, double rx_wall_s);
  bool known() const { return n_ > 0; }
  double newest_time_s() const { return newest_s_; }
  double now_s(double wall_s) const;  // requires known()

 private:
  double scale_;
  double offsets_s_[kWindow] = {};
  int n_ = 0, next_ = 0;
  double newest_s_ = 0.0;
  bool have_newest_ = false;
};

}  // namespace tether::fw
