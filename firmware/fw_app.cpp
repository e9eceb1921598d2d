#include "firmware/fw_app.hpp"

#include <signal.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <spdlog/async.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "can/bus/bus.hpp"
#include "common/config.hpp"
#include "common/physics.hpp"
#include "firmware/fw_node.hpp"
#include "firmware/rate_loop.hpp"
#include "firmware/state_file.hpp"
#include "firmware/telemetry.hpp"

namespace tether::fw {

namespace {

constexpr int64_t kHeartbeatPeriodNs = kNsPerS;
constexpr int64_t kStaleWallFloorNs = 50'000'000;  // real time: stale needs >= 50 ms wall too
constexpr int64_t kProgressPeriodNs = 10 * kNsPerS;
constexpr int64_t kLockstepStatusPeriodNs = 10'000'000;
constexpr int64_t kNoSampleGraceNs = 10'000'000;
constexpr int kRepublishTries = 2;

bool number(const std::string& text, const char* opt, double& v, std::string& err) {
  if (!parse_finite_double(text, v)) {
    err = std::string(opt) + " '" + text + "': not a finite number";
    return false;
  }
  return true;
}

bool set_param(Params& p, const char* key, const char* opt, double v, std::string& err) {
  const ParamSpec* spec = find_param(key);
  ConfigError ce;
  if (spec == nullptr || !check_param_value(*spec, v, opt, ce)) {
    err = ce.message.empty() ? std::string(opt) + ": unknown parameter" : ce.message;
    return false;
  }
  spec->set(p, v);
  return true;
}

// Counts events and lets one through per interval (wall ns).
class Throttle {
 public:
  explicit Throttle(int64_t interval_ns) : interval_ns_(interval_ns) {}
  bool hit(int64_t now_ns) {
    ++count_;
    ++since_;
    if (logged_ && now_ns - last_ns_ < interval_ns_) return false;
    logged_ = true;
    last_ns_ = now_ns;
    return true;
  }
  uint64_t take_since() {
    const uint64_t s = since_;
    since_ = 0;
    return s;
  }
  uint64_t count() const { return count_; }

 private:
  int64_t interval_ns_;
  int64_t last_ns_ = 0;
  bool logged_ = false;
  uint64_t count_ = 0, since_ = 0;
};

std::shared_ptr<spdlog::logger> make_logger(const std::string& level) {
  if (spdlog::thread_pool() == nullptr) spdlog::init_thread_pool(8192, 1);
  auto sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  auto log = std::make_shared<spdlog::async_logger>("tether-fw", sink, spdlog::thread_pool(),
                                                    spdlog::async_overflow_policy::overrun_oldest);
  log->set_level(spdlog::level::from_str(level));
  log->set_pattern("%H:%M:%S.%e [%n] %^%l%$ %v");
  return log;
}

struct Runner {
  const FwOptions& o;
  Controller& ctl;
  FwNode& node;
  TelemetryWriter& tel;
  spdlog::logger& log;
  const std::atomic<bool>& stop;
  int64_t start_ns;

  std::unique_ptr<RateLoop> loop_owner{};
  RateLoop* loop = nullptr;
  StateSaver* saver = nullptr;
  int64_t next_hb_ns = 0;
  bool hb_boot_sent = false;
  int64_t next_progress_ns = 0;
  int64_t last_status_ns = INT64_MIN / 2;
  uint64_t step_resends = 0;
  uint64_t wait_cycles = 0;
  uint64_t steps_without_sample = 0;
  int64_t worst_exec_ns = 0;  // lockstep (real time: the RateLoop's)
  ControllerOutput last_out{};
  SensedInput last_sample{};
  bool have_sample = false;
  double min_cmd_ohm = INFINITY, max_cmd_ohm = -INFINITY;
  Mode last_mode = Mode::Boot;
  Throttle mode_log{kNsPerS}, e2e_log{5 * kNsPerS}, op_log{kNsPerS}, act_log{5 * kNsPerS},
      foreign_log{5 * kNsPerS};
  uint64_t op_by_result[5]{};
  const char* stop_reason = "signal";

  uint64_t slips() const { return loop ? loop->stats().slips : 0; }
  int64_t worst_exec() const { return loop ? loop->stats().worst_exec_ns : worst_exec_ns; }

  void heartbeat(int64_t now) {
    if (now < next_hb_ns) return;
    const auto uptime = static_cast<uint32_t>((now - start_ns) / kNsPerS);
    node.send_heartbeat(hb_boot_sent ? can::NodeState::Operational : can::NodeState::BootUp,
                        uptime);
    // CANopen style: one boot-up message, then Operational heartbeats; the first Operational
    // one follows at once so that a restart shortly after start is still visible as a
    // BootUp after a non-BootUp state.
    next_hb_ns = hb_boot_sent ? now + kHeartbeatPeriodNs : now;
    hb_boot_sent = true;
  }

  void operator_commands(int64_t now) {
    can::OperatorCommand cmd;
    while (node.pop_operator(cmd)) {
      const OperatorRequest r = to_request(cmd);
      const RequestResult res = ctl.request(r);
      ++op_by_result[static_cast<size_t>(res)];
      if (res == RequestResult::Accepted && saver != nullptr) saver->post(snapshot(ctl));
      if (op_log.hit(now)) {
        const uint64_t n = op_log.take_since();
        if (res == RequestResult::Accepted) {
          log.info("operator: mode {} target {} gains {} -> {} (mode {}, target {:.3f} deg){}",
                   to_string(r.mode), r.set_target ? "set" : "kept", r.set_gains ? "set" : "kept",
                   to_string(res), to_string(ctl.mode()), rad_to_deg(ctl.target_rad()),
                   n > 1 ? fmt::format(" [{} commands in the last second]", n) : "");
        } else {
          log.warn("operator command rejected: {} (rejected so far: {})", to_string(res),
                   ctl.counters().requests_rejected);
        }
      }
    }
  }

  // Stall watch: the loops never block longer than one period (real time) or a few ms
  // (lockstep), so a longer gap between two iterations means the process itself did not run.
  int64_t last_tick_ns = 0;
  int64_t stall_limit_ns = kNsPerS;
  bool stall_pending = false;
  uint64_t stalls = 0;
  int64_t longest_stall_ns = 0;
  void tick(int64_t now) {
    const int64_t gap = now - last_tick_ns;
    if (last_tick_ns != 0 && gap > stall_limit_ns) {
      stall_pending = true;
      ++stalls;
      longest_stall_ns = std::max(longest_stall_ns, gap);
      log.warn("controller process stalled for {:.3f} s of wall time (stall {})",
               static_cast<double>(gap) / 1e9, stalls);
    }
    last_tick_ns = now;
  }

  ControllerOutput cycle(const SensedInput& in_node, double dt_s, int64_t now, int64_t exec_ns) {
    SensedInput in = in_node;
    in.stalled = stall_pending;
    stall_pending = false;
    const ControllerOutput out = ctl.step(in, dt_s);
    if (in.has_sample) {
      last_sample = in;
      have_sample = true;
    }
    const uint16_t counter = static_cast<uint16_t>(have_sample ? last_sample.sample_counter : 0);
    node.send_setpoint(out, counter);
    // Lockstep runs thousands of cycles per wall second: status at most every 10 ms wall there,
    // and always when the mode or the fault flags change.
    if (!o.lockstep || now - last_status_ns >= kLockstepStatusPeriodNs || out.mode != last_mode ||
        out.fault_flags != last_out.fault_flags) {
      node.send_status(out, slips(), worst_exec());
      last_status_ns = now;
    }
    if (out.setpoint_valid && !out.command.open_circuit) {
      min_cmd_ohm = std::fmin(min_cmd_ohm, out.command.res_u_ohm);
      max_cmd_ohm = std::fmax(max_cmd_ohm, out.command.res_u_ohm);
    }
    if (tel.is_open()) {
      TelemetryRow row{};
      row.t_s = have_sample ? last_sample.sample_time_s : 0.0;
      row.ctrl_time_s = out.time_s;
      row.sample = have_sample ? last_sample.sample_counter : 0;
      row.theta_deg = have_sample ? rad_to_deg(last_sample.x.theta_rad) : 0.0;
      row.rate_rad_s = have_sample ? last_sample.x.rate_rad_s : 0.0;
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
      row.e2e_rejected_total = ctl.counters().e2e_rejected_frames;
      row.cycle_slips = slips();
      row.exec_ns = exec_ns;
      tel.push(row);
    }
    if (out.mode != last_mode && mode_log.hit(now)) {
      const uint64_t n = mode_log.take_since();
      log.info("mode {} -> {} at t = {:.1f} s (faults 0x{:03x}){}", to_string(last_mode),
               to_string(out.mode), out.time_s, out.fault_flags,
               n > 1 ? fmt::format(" [{} mode changes in the last second]", n) : "");
    }
    last_mode = out.mode;
    if ((in.e2e_rejected > 0 || in.e2e_sequence > 0) && e2e_log.hit(now)) {
      log.warn("sensor frames rejected by E2E: {} cycles with rejections in the last interval; "
               "{} corrupt and {} repeated/out of sequence in total",
               e2e_log.take_since(), ctl.counters().e2e_rejected_frames,
               ctl.counters().e2e_sequence_frames);
    }
    if ((out.fault_flags & kFaultActuator) != 0 && act_log.hit(now)) {
      log.warn("actuator does not follow the setpoints: {} cycles flagged in the last interval "
               "(applied {:.2f} Ohm{}{}, commanded {:.2f} Ohm; {} of {} reports disagreed)",
               act_log.take_since(), in.res_applied_ohm, in.open_circuit ? ", open circuit" : "",
               in.setpoint_lost ? ", plant reports setpoint lost" : "", out.command.res_u_ohm,
               ctl.counters().actuator_mismatches, ctl.counters().actuator_reports);
    }
    if (in.foreign_frames > 0 && foreign_log.hit(now)) {
      log.warn("frames on undefined high-priority ids (below 0x100): {} cycles in the last "
               "interval, {} frames in total",
               foreign_log.take_since(), ctl.counters().foreign_frames);
    }
    if (now >= next_progress_ns) {
      next_progress_ns = now + kProgressPeriodNs;
      log.info("t = {:.0f} s ({:.2f} h) theta = {:.3f} deg res_u = {:.2f} Ohm mode {} slips {}",
               have_sample ? last_sample.sample_time_s : 0.0,
               (have_sample ? last_sample.sample_time_s : 0.0) / 3600.0,
               have_sample ? rad_to_deg(last_sample.x.theta_rad) : 0.0, out.command.res_u_ohm,
               to_string(out.mode), slips());
    }
    last_out = out;
    return out;
  }

  bool duration_reached() const {
    return o.duration_s > 0 && have_sample && last_sample.sample_time_s >= o.duration_s - 1e-9;
  }

  void run_realtime() {
    const double period_s = o.params.controller.period_s;
    loop_owner = std::make_unique<RateLoop>(loop_period_ns(period_s, o.time_scale));
    RateLoop& rl = *loop_owner;
    loop = &rl;
    log.info("real time: period {} ns wall ({} s simulation, time scale {})", rl.period_ns(),
             period_s, o.time_scale);
    stall_limit_ns = std::max<int64_t>(kNsPerS, 3 * rl.period_ns());
    rl.start();
    while (!stop.load()) {
      const uint64_t periods = rl.wait_next(&stop);
      if (periods == 0 || stop.load()) break;
      const int64_t now = monotonic_now_ns();
      tick(now);
      node.drain(now, 0);
      operator_commands(now);
      const SensedInput in = node.take_input(now);
      cycle(in, static_cast<double>(periods) * period_s, now, rl.stats().last_exec_ns);
      heartbeat(now);
      if (duration_reached()) {
        stop_reason = "duration";
        break;
      }
    }
  }

  enum class Wait { Sample, Advanced, Stop };
  // Waits (bounded) for a new complete sample. With resend (after SimStep(step_index)):
  // re-sends SimStep on timeout, and returns Advanced when the plant shows it published sample
  // step_index + 1 (a sensor part or its telemetry) but no complete valid sample followed within
  // kNoSampleGraceNs (sensor dropout or invalid readings): the rig must keep stepping so that
  // the controller sees the fault (stale/invalid) and simulation time goes on.
  Wait wait_sample(int64_t resend_after_ns, uint32_t step_index, bool resend) {
    const double dt_s = o.params.controller.period_s;
    int64_t t0 = monotonic_now_ns();
    int64_t last_cycle = t0;
    int republish_requests = 0;
    while (!node.sample_pending()) {
      if (stop.load()) return Wait::Stop;
      const int64_t now = monotonic_now_ns();
      tick(now);
      node.drain(now, 2'000'000);
      const int64_t after = monotonic_now_ns();
      heartbeat(after);
      if (node.sample_pending()) break;
      if (resend && node.plant_reached(step_index + 1) &&
          after - node.reached_since_ns() >= kNoSampleGraceNs &&
          after - t0 >= kNoSampleGraceNs) {
        // The plant stepped but the sample is incomplete: ask for its re-publication (recovers
        // lost frames) a few times before stepping on without it.
        if (++republish_requests <= kRepublishTries) {
          node.send_sim_step(step_index, dt_s);
          ++step_resends;
          t0 = after;
          continue;
        }
        ++steps_without_sample;
        return Wait::Advanced;
      }
      if (resend && after - t0 >= resend_after_ns) {
        node.send_sim_step(step_index, dt_s);
        ++step_resends;
        t0 = after;
      }
      if (after - last_cycle >= kHeartbeatPeriodNs) {  // keep the mode logic alive
        last_cycle = after;
        operator_commands(after);
        ++wait_cycles;
        cycle(node.take_input(after), 0.0, after, 0);
      }
    }
    return Wait::Sample;
  }

  void run_lockstep() {
    const double dt_s = o.params.controller.period_s;
    const auto resend_ns = static_cast<int64_t>(o.step_timeout_s * 1e9);
    log.info("lockstep: dt {} s, SimStep re-sent after {} ms without the next sample", dt_s,
             o.step_timeout_s * 1e3);
    if (wait_sample(resend_ns, 0, false) == Wait::Stop) return;
    uint32_t k = 0;
    while (!stop.load()) {
      const int64_t t_begin = monotonic_now_ns();
      tick(t_begin);
      node.drain(t_begin, 0);
      operator_commands(t_begin);
      const SensedInput in = node.take_input(t_begin);
      if (in.has_sample) k = static_cast<uint32_t>(std::llround(in.sample_time_s / dt_s));
      const int64_t exec = monotonic_now_ns() - t_begin;
      cycle(in, dt_s, t_begin, exec);
      const int64_t t_end = monotonic_now_ns();
      if (t_end - t_begin > worst_exec_ns) worst_exec_ns = t_end - t_begin;
      heartbeat(t_end);
      if (duration_reached() ||
          (o.duration_s > 0 && static_cast<double>(k) * dt_s >= o.duration_s - 1e-9)) {
        stop_reason = "duration";
        return;
      }
      node.send_sim_step(k, dt_s);
      const Wait w = wait_sample(resend_ns, k, true);
      if (w == Wait::Stop) return;
      if (w == Wait::Advanced) ++k;
    }
  }
};

void write_json(std::FILE* f, const Runner& r, const FwOptions& o, const FwNode& node,
                const can::Bus& bus, const TelemetryWriter& tel, const LoopStats* ls,
                double wall_s) {
  const can::BusCounters& bc = bus.counters();
  const ControllerCounters& c = r.ctl.counters();
  const auto& s = node.counters().sensor.by_status;
  auto st = [&s](can::DecodeStatus d) {
    return static_cast<unsigned long long>(s[static_cast<size_t>(d)]);
  };
  std::fprintf(f, "{\"reason\": \"%s\", \"bus\": \"%s\", \"lockstep\": %s, \"time_scale\": %g, ",
               r.stop_reason, o.bus.c_str(), o.lockstep ? "true" : "false", o.time_scale);
  std::fprintf(f, "\"cycles\": %llu, \"cycle_slips\": %llu, \"worst_exec_us\": %.3f, ",
               static_cast<unsigned long long>(c.cycles), static_cast<unsigned long long>(r.slips()),
               static_cast<double>(r.worst_exec()) / 1e3);
  if (ls != nullptr) {
    std::fprintf(f, "\"wake_latency_us\": {\"p50\": %.1f, \"p99\": %.1f, \"max\": %.1f}, ",
                 static_cast<double>(ls->wake_latency.quantile_ns(0.5)) / 1e3,
                 static_cast<double>(ls->wake_latency.quantile_ns(0.99)) / 1e3,
                 static_cast<double>(ls->wake_latency.max_ns()) / 1e3);
  }
  std::fprintf(f, "\"saturated_s\": %.3f, \"safe_s\": %.3f, \"final_mode\": \"%s\", ", c.saturated_s,
               c.safe_s, to_string(r.ctl.mode()));
  std::fprintf(f, "\"final_time_s\": %.3f, \"final_theta_deg\": %.6f, \"target_deg\": %.6f, ",
               r.have_sample ? r.last_sample.sample_time_s : 0.0,
               r.have_sample ? rad_to_deg(r.last_sample.x.theta_rad) : 0.0,
               rad_to_deg(r.ctl.target_rad()));
  std::fprintf(f, "\"min_res_u_ohm\": %.4f, \"max_res_u_ohm\": %.4f, ",
               std::isfinite(r.min_cmd_ohm) ? r.min_cmd_ohm : 0.0,
               std::isfinite(r.max_cmd_ohm) ? r.max_cmd_ohm : 0.0);
  std::fprintf(f,
               "\"e2e_rejected\": {\"wrong_crc\": %llu, \"wrong_sequence\": %llu, \"repeated\": "
               "%llu, \"wrong_length\": %llu, \"out_of_range\": %llu}, \"e2e_some_lost\": %llu, ",
               st(can::DecodeStatus::WrongCrc), st(can::DecodeStatus::WrongSequence),
               st(can::DecodeStatus::Repeated), st(can::DecodeStatus::WrongLength),
               st(can::DecodeStatus::OutOfRange), st(can::DecodeStatus::OkSomeLost));
  std::fprintf(f, "\"faults\": {");
  for (int b = 0; b < kFaultBitCount; ++b) {
    std::fprintf(f, "%s\"%s\": {\"events\": %llu, \"cycles\": %llu}", b ? ", " : "",
                 fault_bit_name(b), static_cast<unsigned long long>(c.fault_events[static_cast<size_t>(b)]),
                 static_cast<unsigned long long>(c.fault_cycles[static_cast<size_t>(b)]));
  }
  std::fprintf(f, "}, \"safe_entries\": %llu, \"recoveries\": %llu, \"guard_trips\": %llu, ",
               static_cast<unsigned long long>(c.safe_entries),
               static_cast<unsigned long long>(c.recoveries),
               static_cast<unsigned long long>(c.guard_trips));
  std::fprintf(f, "\"actuator_reports\": %llu, \"actuator_mismatches\": %llu, \"foreign_frames\": %llu, "
               "\"stalls\": %llu, \"longest_stall_s\": %.3f, \"safe_damping_cycles\": %llu, ",
               static_cast<unsigned long long>(c.actuator_reports),
               static_cast<unsigned long long>(c.actuator_mismatches),
               static_cast<unsigned long long>(c.foreign_frames),
               static_cast<unsigned long long>(r.stalls), static_cast<double>(r.longest_stall_ns) / 1e9,
               static_cast<unsigned long long>(c.safe_damping_cycles));
  std::fprintf(f,
               "\"samples_used\": %llu, \"samples_rejected\": %llu, \"requests_accepted\": %llu, "
               "\"requests_rejected\": %llu, \"step_resends\": %llu, \"steps_without_sample\": %llu, "
               "\"plant_restarts\": %llu, "
               "\"heartbeat_losses\": %llu, \"csv_rows\": %llu, \"csv_rows_dropped\": %llu, "
               "\"bus_rx_dropped\": %llu, \"bus_tx_queue_full\": %llu, \"bus_tx_errors\": %llu, "
               "\"wall_s\": %.3f}\n",
               static_cast<unsigned long long>(c.samples_used),
               static_cast<unsigned long long>(c.samples_rejected),
               static_cast<unsigned long long>(c.requests_accepted),
               static_cast<unsigned long long>(c.requests_rejected),
               static_cast<unsigned long long>(r.step_resends),
               static_cast<unsigned long long>(r.steps_without_sample),
               static_cast<unsigned long long>(node.counters().plant_restarts),
               static_cast<unsigned long long>(node.counters().heartbeat_losses),
               static_cast<unsigned long long>(tel.rows_written()),
               static_cast<unsigned long long>(tel.rows_dropped()),
               static_cast<unsigned long long>(bc.rx_dropped),
               static_cast<unsigned long long>(bc.tx_queue_full),
               static_cast<unsigned long long>(bc.tx_errors), wall_s);
}

extern "C" void on_stop_signal(int);
std::atomic<bool>* g_stop_flag = nullptr;
extern "C" void on_stop_signal(int) {
  if (g_stop_flag != nullptr) g_stop_flag->store(true);
}

}  // namespace

ParseResult parse_fw_args(int argc, const char* const* argv, FwOptions& out) {
  ParseResult res;
  FwOptions o;
  std::string time_scale = "1", target, wn, zeta, duration = "0", config, mode = "standby";
  std::string step_timeout = "0.1", hb_timeout = "3.5";
  std::vector<std::string> sets;
  CLI::App app{"tether-fw: flight controller of the tether-hil rig (Eq. 13 over CAN)", "tether-fw"};
  app.add_option("--bus", o.bus, "bus: vcan0/can0 (SocketCAN), unix:NAME or mem:NAME")
      ->capture_default_str();
  app.add_flag("--lockstep", o.lockstep, "lockstep timing (controller drives the plant)");
  app.add_option("--time-scale", time_scale, "simulation seconds per wall second (real time)");
  auto* opt_target =
      app.add_option("--target", target, "target angle theta2f, deg (default controller.target_deg)");
  auto* opt_wn = app.add_option("--wn", wn, "closed-loop natural frequency, rad/s");
  auto* opt_zeta = app.add_option("--zeta", zeta, "closed-loop damping ratio");
  app.add_option("--mode", mode, "initial mode after BOOT/STANDBY")
      ->check(CLI::IsMember({"hold", "maneuver", "standby"}));
  app.add_option("--duration-s", duration, "stop when the sample time reaches this (0: never)");
  app.add_option("--csv", o.csv, "controller telemetry CSV");
  app.add_option("--json-summary", o.json_summary, "write the final summary as JSON here");
  app.add_option("--state-file", o.state_file,
                 "operator state (target, gains, mode): restored at start, saved on change");
  app.add_flag("--rt", o.rt, "SCHED_FIFO + mlockall (warns when not permitted)");
  app.add_option("--rt-priority", o.rt_priority, "SCHED_FIFO priority with --rt")
      ->check(CLI::Range(1, 99));
  auto* opt_config = app.add_option("--config", config, "TOML parameter file");
  app.add_option("--set", sets, "section.key=value override (repeatable)");
  app.add_option("--step-timeout-s", step_timeout, "lockstep: wall wait before re-sending SimStep");
  app.add_option("--heartbeat-timeout-s", hb_timeout, "plant heartbeat timeout, wall seconds");
  uint32_t stale_cycles = 0, recover_cycles = 0;
  auto* opt_stale =
      app.add_option("--stale-cycles", stale_cycles,
                     "= --set safety.stale_cycles=N: cycles without a sample -> stale (default: "
                     "3, and in real time at least 50 ms of wall time)")
          ->check(CLI::Range(1, 100000));
  auto* opt_recover =
      app.add_option("--recover-cycles", recover_cycles,
                     "= --set safety.recover_cycles=N: healthy samples to leave SAFE")
          ->check(CLI::Range(1, 100000));
  app.add_option("--log-level", o.log_level, "trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    res.exit_code = e.get_exit_code() == 0 ? 0 : 2;
    res.message = e.get_exit_code() == 0 ? app.help() : std::string("tether-fw: ") + e.what();
    return res;
  } catch (const std::exception& e) {
    res.exit_code = 2;
    res.message = std::string("tether-fw: ") + e.what();
    return res;
  }
  auto fail = [&res](const std::string& m) {
    res.exit_code = 2;
    res.message = "tether-fw: " + m;
    return res;
  };
  std::string err;
  if (o.bus.empty()) return fail("--bus: empty bus spec");
  if (!number(time_scale, "--time-scale", o.time_scale, err)) return fail(err);
  if (!(o.time_scale > 0.0) || o.time_scale > 1e9) return fail("--time-scale must be in (0, 1e9]");
  if (!number(duration, "--duration-s", o.duration_s, err)) return fail(err);
  if (o.duration_s < 0.0) return fail("--duration-s must be >= 0");
  if (!number(step_timeout, "--step-timeout-s", o.step_timeout_s, err)) return fail(err);
  if (!(o.step_timeout_s >= 0.001 && o.step_timeout_s <= 60.0)) {
    return fail("--step-timeout-s must be in [0.001, 60]");
  }
  if (!number(hb_timeout, "--heartbeat-timeout-s", o.heartbeat_timeout_s, err)) return fail(err);
  if (!(o.heartbeat_timeout_s >= 1.0 && o.heartbeat_timeout_s <= 3600.0)) {
    return fail("--heartbeat-timeout-s must be in [1, 3600]");
  }
  if (!parse_mode_request(mode.c_str(), o.mode)) return fail("--mode: " + mode);

  ConfigError ce;
  if (opt_config->count() > 0) {
    if (config.empty()) return fail("--config: empty file name");
    if (!apply_config_file(o.params, config, ce)) return fail(ce.message);
  }
  for (const auto& s : sets) {
    if (!apply_set(o.params, s, ce)) return fail(ce.message);
  }
  double v = 0;
  if (opt_target->count() > 0) {
    if (!number(target, "--target", v, err) ||
        !set_param(o.params, "controller.target_deg", "--target", v, err)) {
      return fail(err);
    }
  }
  if (opt_wn->count() > 0) {
    if (!number(wn, "--wn", v, err) ||
        !set_param(o.params, "controller.wn_rad_s", "--wn", v, err)) {
      return fail(err);
    }
  }
  if (opt_zeta->count() > 0) {
    if (!number(zeta, "--zeta", v, err) || !set_param(o.params, "controller.zeta", "--zeta", v, err)) {
      return fail(err);
    }
  }
  if (opt_stale->count() > 0) o.params.safety.stale_cycles = stale_cycles;
  if (opt_recover->count() > 0) o.params.safety.recover_cycles = recover_cycles;
  if (!o.state_file.empty()) {
    PersistentState ps;
    bool exists = false;
    if (!read_state_file(o.state_file, ps, exists, err)) return fail(err);
    if (exists) {
      if (!(ps.target_rad > -std::numbers::pi && ps.target_rad <= std::numbers::pi) ||
          !check_gains(ps.wn_rad_s, ps.zeta)) {
        return fail("state file '" + o.state_file + "': target or gains out of range");
      }
      o.params.controller.target_deg = rad_to_deg(ps.target_rad);
      o.params.controller.wn_rad_s = ps.wn_rad_s;
      o.params.controller.zeta = ps.zeta;
      o.mode = ps.mode;
      o.state_restored = true;
    }
  }
  if (!validate(o.params, ce)) return fail(ce.message);
  const Physics ph = model_physics(o.params);  // the controller's model (model.*), not the truth
  const TargetCheck tc = check_target(ph, deg_to_rad(o.params.controller.target_deg));
  if (!tc.ok) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "target %.4g deg: ", o.params.controller.target_deg);
    return fail(buf + std::string(tc.reason));
  }
  if (!check_gains(o.params.controller.wn_rad_s, o.params.controller.zeta)) {
    return fail("gains out of range");
  }
  if (!o.lockstep && loop_period_ns(o.params.controller.period_s, o.time_scale) == 0) {
    return fail("controller.period_s / --time-scale is not a usable loop period (>= 1 us)");
  }
  if (o.lockstep && o.params.controller.period_s > 1048.0) {
    return fail("--lockstep: controller.period_s above the SimStep frame's 1048 s");
  }
  o.limits = o.params.safety;
  if (!o.lockstep && o.params.safety.stale_cycles == SafetyParams{}.stale_cycles) {
    // Real time at a high time scale: a cycle is milliseconds of wall time, and a shared host
    // delays a process by tens of ms now and then. Stale must mean lost samples, not that
    // (unless safety.stale_cycles was changed from its default: --stale-cycles, --set, config).
    const int64_t period_ns = loop_period_ns(o.params.controller.period_s, o.time_scale);
    const int64_t floor_cycles = (kStaleWallFloorNs + period_ns - 1) / period_ns;
    if (floor_cycles > static_cast<int64_t>(o.limits.stale_cycles)) {
      o.limits.stale_cycles = static_cast<uint32_t>(std::min<int64_t>(floor_cycles, 100000));
    }
  }
  out = o;
  res.run = true;
  return res;
}

void install_stop_signals(std::atomic<bool>* flag) {
  g_stop_flag = flag;
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

int run_fw(const FwOptions& o, const std::atomic<bool>& stop) {
  const int64_t start_ns = monotonic_now_ns();
  auto log = make_logger(o.log_level);
  can::OpenResult ob = can::open_bus(o.bus);
  if (!ob.bus) {
    std::fprintf(stderr, "tether-fw: %s\n", ob.error.c_str());
    return 1;
  }
  auto tel = std::make_unique<TelemetryWriter>();
  std::string err;
  if (!o.csv.empty() && !tel->open(o.csv, o.lockstep, err)) {
    std::fprintf(stderr, "tether-fw: %s\n", err.c_str());
    return 1;
  }
  std::FILE* json = nullptr;
  if (!o.json_summary.empty()) {
    json = std::fopen(o.json_summary.c_str(), "w");
    if (json == nullptr) {
      std::fprintf(stderr, "tether-fw: cannot open --json-summary '%s'\n", o.json_summary.c_str());
      return 1;
    }
  }
  if (o.rt) {
    std::string w;
    if (apply_realtime(o.rt_priority, w)) {
      log->info("--rt: SCHED_FIFO priority {} and mlockall active", o.rt_priority);
    } else {
      log->warn("--rt: {}", w);
    }
  }
  const Physics ph = model_physics(o.params);  // the controller's model (model.*), not the truth
  Controller ctl(ph, o.limits, o.mode);
  NodeConfig nc;
  nc.heartbeat_timeout_ns = static_cast<int64_t>(o.heartbeat_timeout_s * 1e9);
  nc.e2e_timeout_cycles = o.limits.stale_cycles;
  auto node = std::make_unique<FwNode>(*ob.bus, nc, start_ns);
  if (!node->install_filters()) log->warn("bus {}: receive filters refused, reading all frames", o.bus);
  log->info("bus {} target {:.4f} deg (Res_u* {:.2f} Ohm) wn {} zeta {} initial mode {}", o.bus,
            o.params.controller.target_deg, ctl.target_res_u_ohm(), ctl.wn_rad_s(), ctl.zeta(),
            to_string(o.mode));
  log->info("physics: model (the controller's model.* parameters; {} differ from the truth)",
            model_mismatch(o.params).size());
  log->info("faults: stale after {} cycles, recover after {}, actuator mismatch after {}",
            o.limits.stale_cycles, o.limits.recover_cycles, o.limits.actuator_mismatch_cycles);
  Runner r{o, ctl, *node, *tel, *log, stop, start_ns};
  StateSaver saver;
  if (!o.state_file.empty()) {
    saver.start(o.state_file);
    saver.post(snapshot(ctl));
    r.saver = &saver;
    if (o.state_restored) {
      log->info("state file {}: resumed target {:.4f} deg, wn {}, zeta {}, mode {}", o.state_file,
                rad_to_deg(ctl.target_rad()), ctl.wn_rad_s(), ctl.zeta(), to_string(o.mode));
    }
  }
  r.next_progress_ns = start_ns + kProgressPeriodNs;
  r.heartbeat(start_ns);
  if (o.lockstep) {
    r.run_lockstep();
  } else {
    r.run_realtime();
  }
  const double wall_s = static_cast<double>(monotonic_now_ns() - start_ns) / 1e9;
  tel->close();
  saver.stop();
  if (saver.failures() > 0) log->error("state file {}: {} writes failed", o.state_file, saver.failures());
  const ControllerCounters& c = ctl.counters();
  const auto& s = node->counters().sensor.by_status;
  auto st = [&s](can::DecodeStatus d) {
    return static_cast<unsigned long long>(s[static_cast<size_t>(d)]);
  };
  std::printf(
      "tether-fw summary: reason=%s cycles=%llu slips=%llu worst_exec_us=%.1f saturated_s=%.1f "
      "e2e_rejected{crc=%llu,sequence=%llu,repeated=%llu,length=%llu,range=%llu} "
      "final_mode=%s t_s=%.3f theta_deg=%.4f target_deg=%.4f safe_entries=%llu guard_trips=%llu "
      "csv_rows=%llu dropped=%llu wall_s=%.2f\n",
      r.stop_reason, static_cast<unsigned long long>(c.cycles),
      static_cast<unsigned long long>(r.slips()), static_cast<double>(r.worst_exec()) / 1e3,
      c.saturated_s, st(can::DecodeStatus::WrongCrc), st(can::DecodeStatus::WrongSequence),
      st(can::DecodeStatus::Repeated), st(can::DecodeStatus::WrongLength),
      st(can::DecodeStatus::OutOfRange), to_string(ctl.mode()),
      r.have_sample ? r.last_sample.sample_time_s : 0.0,
      r.have_sample ? rad_to_deg(r.last_sample.x.theta_rad) : 0.0, rad_to_deg(ctl.target_rad()),
      static_cast<unsigned long long>(c.safe_entries),
      static_cast<unsigned long long>(c.guard_trips),
      static_cast<unsigned long long>(tel->rows_written()),
      static_cast<unsigned long long>(tel->rows_dropped()), wall_s);
  std::fflush(stdout);
  if (json != nullptr) {
    write_json(json, r, o, *node, *ob.bus, *tel, r.loop ? &r.loop->stats() : nullptr, wall_s);
    std::fclose(json);
  }
  log->info("stopped ({})", r.stop_reason);
  log->flush();
  spdlog::shutdown();
  return 0;
}

}  // namespace tether::fw
