#include "firmware/fw_app.hpp"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <numbers>
#include <spdlog/async.h>
#include <spdlog/fmt/fmt.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "can/bus/bus.hpp"
#include "can/bus/pump.hpp"
#include "can/codec/catalogue.hpp"
#include "common/cli_error.hpp"
#include "common/cli_number.hpp"
#include "common/config.hpp"
#include "common/config_digest.hpp"
#include "common/json.hpp"
#include "common/realtime.hpp"
#include "common/physics.hpp"
#include "firmware/fw_node.hpp"
#include "firmware/lockstep.hpp"
#include "firmware/rate_loop.hpp"
#include "firmware/reporter.hpp"
#include "firmware/state_file.hpp"
#include "firmware/telemetry.hpp"
#include "firmware/wire_map.hpp"

namespace tether::fw {

void PlantClock::sample(double time_s, double rx_wall_s) {
  if (!std::isfinite(time_s) || !std::isfinite(rx_wall_s) || !(scale_ > 0.0)) return;
  if (have_newest_ && time_s < newest_s_) n_ = next_ = 0;  // the plant's clock went back: a new plant
  newest_s_ = time_s;
  have_newest_ = true;
  offsets_s_[next_] = rx_wall_s - time_s / scale_;
  next_ = (next_ + 1) % kWindow;
  n_ = std::min(n_ + 1, kWindow);
}

double PlantClock::now_s(double wall_s) const {
  double off = offsets_s_[0];
  for (int i = 1; i < n_; ++i) off = std::min(off, offsets_s_[i]);
  return std::max(newest_s_, scale_ * (wall_s - off));
}

namespace {

constexpr const char* kProgram = "tether-fw";
// The latest simulation time a SensorTime frame carries (catalogue.hpp): a longer run cannot end.
constexpr double kWireSimTimeMax_s =
    can::frame_spec(can::FrameId::SensorTime).signals[can::signal_index(can::FrameId::SensorTime, "sim_time_s")].max;
constexpr int64_t kHeartbeatPeriodNs = kNsPerS;
constexpr int64_t kDigestWaitNs = 3 * kNsPerS;  // the plant sends its digest with every 1 s heartbeat
constexpr int64_t kStaleWallFloorNs = 50'000'000;  // real time: stale needs >= 50 ms wall too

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

// --spin-us takes the range of the parameter its default comes from (controller.rt_spin_us).
CLI::Range spin_us_range() {
  const ParamSpec* spec = find_param("controller.rt_spin_us");
  assert(spec != nullptr && spec->kind == ParamKind::Integer);
  return CLI::Range(static_cast<int64_t>(spec->min), static_cast<int64_t>(spec->max));
}

std::shared_ptr<spdlog::logger> make_logger(const std::string& level) {
  if (spdlog::thread_pool() == nullptr) spdlog::init_thread_pool(8192, 1);
  auto sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  auto log = std::make_shared<spdlog::async_logger>("tether-fw", sink, spdlog::thread_pool(),
                                                    spdlog::async_overflow_policy::overrun_oldest);
  log->set_level(spdlog::level::from_str(level));
  log->set_pattern("%H:%M:%S.%e [%n] %^%l%$ %v");
  return log;
}

// The read/update/write loop around the pure parts: the pump moves frames between the bus and
// the node, the Controller steps, the LockstepDriver (lockstep) or the RateLoop (real time)
// paces, the Reporter tells.
struct Runner {
  const FwOptions& o;
  Controller& ctl;
  FwNode& node;
  can::BusPump& pump;
  TelemetryWriter& tel;
  spdlog::logger& log;
  const std::atomic<bool>& stop;
  int64_t start_ns;

  Reporter rep{log, start_ns};
  StallWatch stall{log, kNsPerS};
  StatusPacer pacer{o.lockstep};
  std::unique_ptr<RateLoop> loop{};
  std::unique_ptr<LockstepDriver> lockstep{};
  StateSaver* saver = nullptr;
  PersistentState posted{};           // the state last handed to the saver
  ControllerOutput last_out{};        // the newest cycle's output (the summary's estimator_state)
  bool have_accepted = false;         // a sample whose time the controller accepted
  double accepted_time_s = 0.0;       // that time: what the duration is measured on
  int64_t next_hb_ns = 0;
  bool hb_boot_sent = false;
  int64_t worst_exec_ns = 0;  // lockstep (real time: the RateLoop's)
  int64_t loop_slice_ns = -1;  // the loop thread's SCHED_OTHER slice as the kernel reports it (-1: FIFO)
  const char* stop_reason = "signal";
  // Configuration digest (common/config_digest.hpp): this controller's hashes, what differs.
  std::array<uint32_t, kSharedValues.size()> my_digest = own_digest(o);
  std::string config_mismatch{};
  bool config_agreed = false;
  bool config_warned = false;

  static std::array<uint32_t, kSharedValues.size()> own_digest(const FwOptions& opt) {
    std::array<uint32_t, kSharedValues.size()> h{};
    for (std::size_t i = 0; i < h.size(); ++i) h[i] = shared_value_hash(i, SharedConfig{opt.params, opt.lockstep});
    return h;
  }

  // The plant's digest agreed, or none came within kDigestWaitNs (an older plant: not checked).
  bool config_settled() const { return config_agreed || config_warned; }

  // After every receive: true when the plant's complete digest differs from ours (the run
  // stops at once: no further setpoint). A plant that sends no digest within
  // kDigestWaitNs of wall time (an older tether-plant) is warned about once and not checked.
  bool config_differs(int64_t now) {
    const PlantDigest& d = node.plant_digest();
    if (!d.complete()) {
      if (!config_warned && d.frames == 0 && now - start_ns > kDigestWaitNs) {
        log.warn("the plant sent no configuration digest within {} s (an older tether-plant?): "
                 "shared values not checked", kDigestWaitNs / kNsPerS);
        config_warned = true;
      }
      return false;
    }
    bool same = d.count == my_digest.size();
    for (std::size_t i = 0; same && i < my_digest.size(); ++i) same = d.hash[i] == my_digest[i];
    if (same) {
      if (!config_agreed) log.info("configuration: the plant's digest agrees ({} shared values)", d.count);
      config_agreed = true;
      return false;
    }
    const std::size_t n = std::min<std::size_t>(d.count, PlantDigest::kMaxItems);
    config_mismatch = describe_digest_mismatch(d.count, std::span<const uint32_t>(d.hash.data(), n),
                                               SharedConfig{o.params, o.lockstep}, "the plant");
    stop_reason = "config";
    return true;
  }

  uint64_t slips() const { return loop ? loop->stats().slips : 0; }
  int64_t worst_exec() const { return loop ? loop->stats().worst_exec_ns : worst_exec_ns; }
  uint64_t step_resends() const { return lockstep ? lockstep->step_resends() : 0; }
  uint64_t steps_without_sample() const { return lockstep ? lockstep->steps_without_sample() : 0; }
  uint64_t step_resyncs() const { return lockstep ? lockstep->step_resyncs() : 0; }

  // Read: every frame pending (after waiting at most wait_ns for the first), received at now_ns.
  // Returns true when it ended on an empty queue.
  bool receive(int64_t wait_ns, int64_t now_ns) {
    const can::BusStatus s = pump.receive(wait_ns, [&](const can::RxFrame& rx) {
      node.on_frame(rx.frame, now_ns);
      note_newest_sample(rx.timestamp_ns);
    });
    if (s == can::BusStatus::Error || s == can::BusStatus::Closed) node.count_receive_error();
    return s == can::BusStatus::Timeout;
  }
  // Real time: the plant's clock (PlantClock) from the kernel receive timestamp (CLOCK_REALTIME)
  // of the frame that completed each new sample; SensedInput::plant_time_s for the minimum-time
  // law's latency.
  SampleInfo newest_seen{};
  PlantClock plant_clock{o.time_scale};
  void note_newest_sample(int64_t rx_realtime_ns) {
    const SampleInfo& n = node.newest_sample();
    if (!n.valid || (newest_seen.valid && n.counter == newest_seen.counter && n.time_s == newest_seen.time_s)) return;
    newest_seen = n;
    if (rx_realtime_ns > 0) plant_clock.sample(n.time_s, static_cast<double>(rx_realtime_ns) * 1e-9);
  }
  LatencyHistogram sample_age{};  // wall ns, per real-time cycle
  SensedInput with_plant_time(SensedInput in) {
    if (!plant_clock.known() || !(o.time_scale > 0.0)) return in;
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);
    const double plant_s = plant_clock.now_s(static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9);
    sample_age.add(static_cast<int64_t>((plant_s - plant_clock.newest_time_s()) / o.time_scale * 1e9));
    in.has_plant_time = true;
    in.plant_time_s = plant_s;
    in.plant_time_margin_s = static_cast<double>(kCommandArrivalMarginNs) * 1e-9 * o.time_scale;
    return in;
  }
  // Write: the node's outbox (held while hold_tx: a cycle's frames then leave as one batch).
  bool hold_tx = false;
  void flush() {
    if (hold_tx || node.outbox().empty()) return;
    node.count_send_failures(pump.send(node.outbox(), 0));
    node.clear_outbox();
  }

  void heartbeat(int64_t now) {
    if (now < next_hb_ns) return;
    const auto uptime = static_cast<uint32_t>((now - start_ns) / kNsPerS);
    node.send_heartbeat(hb_boot_sent ? can::NodeState::Operational : can::NodeState::BootUp,
                        uptime);
    flush();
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
      if (res == RequestResult::Accepted) save_state();
      rep.operator_request(r, res, ctl.mode(), ctl.target_rad(), ctl.counters().requests_rejected,
                           now);
    }
    can::OperatorLaw law;
    while (node.pop_law(law)) {
      const OperatorRequest r = to_request(law);
      const RequestResult res = ctl.request(r);
      if (res == RequestResult::Accepted) save_state();
      rep.operator_request(r, res, ctl.mode(), ctl.target_rad(), ctl.counters().requests_rejected,
                           now);
    }
  }

  // Hands the controller's state to the saver when it changed (operator commands, auto SAFE).
  void save_state() {
    if (saver == nullptr) return;
    const PersistentState s = snapshot(ctl);
    if (s == posted) return;
    saver->post(s);
    posted = s;
  }

  // Update: one control cycle on `in` with dt_s, then its setpoint and (paced) status.
  ControllerOutput cycle(const SensedInput& in_node, double dt_s, int64_t now, int64_t exec_ns) {
    SensedInput in = in_node;
    in.stalled = stall.take_pending();
    const ControllerOutput out = ctl.step(in, dt_s);
    last_out = out;
    if (in.has_sample && out.sample_time_plausible) {
      have_accepted = true;
      accepted_time_s = in.sample_time_s;
    }
    save_state();
    const TelemetryRow row = rep.cycle(in, out, ctl.counters(), slips(), exec_ns, now);
    node.send_setpoint(out, rep.setpoint_counter());
    if (pacer.due(now, out.mode, out.fault_flags)) node.send_status(out, slips(), worst_exec());
    flush();
    if (tel.is_open()) tel.push(row);
    return out;
  }

  // Only sample times the controller accepted count (ControllerOutput::sample_time_plausible:
  // the plant's clock, even when the reading was rejected): a forged far-future time ends nothing.
  bool duration_reached() const {
    return o.duration_s > 0 && have_accepted && accepted_time_s >= o.duration_s - 1e-9;
  }

  void run_realtime() {
    const double period_s = o.params.controller.period_s;
    loop = std::make_unique<RateLoop>(loop_period_ns(period_s, o.time_scale), o.spin_ns);
    RateLoop& rl = *loop;
    log.info("real time: period {} ns wall ({} s simulation, time scale {}), spin {} us", rl.period_ns(),
             period_s, o.time_scale, rl.spin_ns() / 1000);
    stall.set_limit(std::max<int64_t>(kNsPerS, 3 * rl.period_ns()));
    rl.start();
    while (!stop.load()) {
      const uint64_t periods = rl.wait_next(&stop);
      if (periods == 0 || stop.load()) break;
      const int64_t now = monotonic_now_ns();
      stall.tick(now);
      receive(0, now);
      if (config_differs(now)) break;
      operator_commands(now);
      hold_tx = true;
      SensedInput in = with_plant_time(node.take_input(now));
      in.command_timing_unknown = true;  // real time (firmware/controller.hpp, "predict")
      cycle(in, static_cast<double>(periods) * period_s, now, rl.stats().last_exec_ns);
      heartbeat(now);
      hold_tx = false;
      const int64_t t_send = monotonic_now_ns();
      flush();
      rl.record_send(monotonic_now_ns() - t_send);
      if (duration_reached()) {
        stop_reason = "duration";
        break;
      }
    }
  }

  void run_lockstep() {
    const double dt_s = o.params.controller.period_s;
    LockstepConfig lc;
    lc.dt_s = dt_s;
    lc.resend_after_ns = static_cast<int64_t>(o.step_timeout_s * 1e9);
    lc.duration_s = o.duration_s;
    log.info("lockstep: dt {} s, SimStep re-sent after {} ms without the next sample", dt_s,
             o.step_timeout_s * 1e3);
    lockstep = std::make_unique<LockstepDriver>(lc, monotonic_now_ns());
    LockstepDriver& d = *lockstep;
    auto send_step = [&] {
      node.send_sim_step(d.step_index(), dt_s);
      flush();
    };
    int64_t now_hint = -1;  // after a step: the cycle's end time serves as the next "now"
    while (!stop.load()) {
      const int64_t now = now_hint >= 0 ? now_hint : monotonic_now_ns();
      now_hint = -1;
      stall.tick(now);
      int64_t wait = config_settled() ? d.wait_ns(now, lockstep_evidence(node, d)) : LockstepDriver::kPollWaitNs;
      wait = std::min(wait, std::max<int64_t>(0, next_hb_ns - now));
      const bool drained = receive(wait, now);
      const int64_t after = monotonic_now_ns();
      if (config_differs(after)) return;
      heartbeat(after);
      if (!config_settled()) continue;  // no step, no cycle before the digest is checked
      int64_t t_end = 0;
      const LockstepIteration it = lockstep_iteration(
          d, after, lockstep_evidence(node, d), send_step,
          [&] {  // dt = 0: keeps the mode logic alive while the plant is silent
            operator_commands(after);
            cycle(node.take_input(after), 0.0, after, 0);
          },
          [&](LockstepCycle& c) {
            const int64_t t_begin = monotonic_now_ns();
            stall.tick(t_begin);
            if (!drained) receive(0, t_begin);  // the queue was empty microseconds ago: no second look
            if (config_differs(t_begin)) return false;
            operator_commands(t_begin);
            const SensedInput in = node.take_input(t_begin);
            // The setpoint, status, heartbeat and SimStep leave together (in this order), so that
            // the plant wakes once per step.
            hold_tx = true;
            const ControllerOutput out = cycle(in, dt_s, t_begin, monotonic_now_ns() - t_begin);
            t_end = monotonic_now_ns();
            worst_exec_ns = std::max(worst_exec_ns, t_end - t_begin);
            heartbeat(t_end);
            hold_tx = false;
            // The step and the duration follow the sample's time only when the controller
            // accepted that time (a restarted plant going back: yes; a forged jump ahead: no).
            c = LockstepCycle{t_end, in.has_sample && out.sample_time_plausible, in.sample_time_s};
            return true;
          });
      if (it == LockstepIteration::Aborted) return;
      if (it == LockstepIteration::Stopped) {
        flush();
        stop_reason = "duration";
        return;
      }
      if (it == LockstepIteration::Stepped) now_hint = t_end;  // microseconds ago: one clock read less
    }
  }
};

// The value as the summary printed it before (fixed decimals), so the numbers stay the same.
double fixed(double v, int decimals) { return std::strtod(fmt::format("{:.{}f}", v, decimals).c_str(), nullptr); }

Json summary_json(const Runner& r, const FwOptions& o, const can::Bus& bus,
                  const TelemetryWriter& tel, double wall_s) {
  const can::BusCounters& bc = bus.counters();
  const ControllerCounters& c = r.ctl.counters();
  const NodeCounters& nc = r.node.counters();
  auto st = [&nc](can::DecodeStatus d) { return nc.sensor.by_status[static_cast<size_t>(d)]; };
  Json j;
  j["reason"] = r.stop_reason;
  j["bus"] = o.bus;
  j["lockstep"] = o.lockstep;
  j["time_scale"] = std::strtod(fmt::format("{:g}", o.time_scale).c_str(), nullptr);
  j["cycles"] = c.cycles;
  j["cycle_slips"] = r.slips();
  j["worst_exec_us"] = fixed(static_cast<double>(r.worst_exec()) / 1e3, 3);
  if (r.loop) {
    const LoopStats& ls = r.loop->stats();
    j["wake_latency_us"] = {
        {"p50", fixed(static_cast<double>(ls.wake_latency.quantile_ns(0.5)) / 1e3, 1)},
        {"p99", fixed(static_cast<double>(ls.wake_latency.quantile_ns(0.99)) / 1e3, 1)},
        {"max", fixed(static_cast<double>(ls.wake_latency.max_ns()) / 1e3, 1)}};
    auto hist = [](const LatencyHistogram& h) {
      return Json{{"p50", fixed(static_cast<double>(h.quantile_ns(0.5)) / 1e3, 1)},
                  {"p99", fixed(static_cast<double>(h.quantile_ns(0.99)) / 1e3, 1)},
                  {"max", fixed(static_cast<double>(h.max_ns()) / 1e3, 1)}};
    };
    j["exec_us"] = hist(ls.exec_time);
    j["send_us"] = hist(ls.send_time);
    // cycle_slips split by where the cycle was late (rate_loop.hpp, SlipSplit).
    j["cycle_slips_late_wake"] = ls.slips_late_wake;
    j["cycle_slips_overrun"] = ls.slips_overrun;
    // Wake-ups >= 1 period late (cyclictest's "late"; rate_loop.hpp), the first of them timed.
    j["late_wakeups"] = ls.late_wakeups;
    Json late = Json::array();
    for (std::size_t i = 0; i < std::min<uint64_t>(ls.late_wakeups, LoopStats::kLateLog); ++i)
      late.push_back({{"t_s", fixed(static_cast<double>(ls.late_log[i].since_start_ns) * 1e-9, 6)},
                      {"late_us", fixed(static_cast<double>(ls.late_log[i].latency_ns) / 1e3, 1)}});
    j["late_wakeups_first"] = late;
    j["loop_start_mono_ns"] = r.loop->start_ns();  // CLOCK_MONOTONIC: t_s above is measured from it
    // The hybrid wake-up (rate_loop.hpp, plan_wake): its span, the sleeps that ended before the
    // deadline (polled the rest) and at or after it, and the polling time in all and per second.
    j["spin_us"] = fixed(static_cast<double>(r.loop->spin_ns()) / 1e3, 1);
    j["spins_early"] = ls.spins_early;
    j["spins_late"] = ls.spins_late;
    j["sleep_latency_us"] = hist(ls.sleep_latency);  // with a spin: the latency it absorbs
    j["spin_cpu_ms"] = fixed(static_cast<double>(ls.spin_ns_total) / 1e6, 3);
    j["spin_cpu_us_per_s"] =
        fixed(wall_s > 0 ? static_cast<double>(ls.spin_ns_total) / 1e3 / wall_s : 0.0, 1);
    // The loop thread's scheduler: SCHED_FIFO (--rt) or SCHED_OTHER with this slice.
    j["loop_sched"] = r.loop_slice_ns >= 0 ? "other" : "fifo";
    if (r.loop_slice_ns >= 0) j["loop_slice_us"] = fixed(static_cast<double>(r.loop_slice_ns) / 1e3, 1);
  }
  j["saturated_s"] = fixed(c.saturated_s, 3);
  j["safe_s"] = fixed(c.safe_s, 3);
  j["final_mode"] = mode_name(r.ctl.mode());
  j["final_time_s"] = fixed(r.rep.last_sample_time_s(), 3);
  j["final_theta_deg"] = fixed(rad_to_deg(r.rep.last_theta_rad()), 6);
  j["target_deg"] = fixed(rad_to_deg(r.ctl.target_rad()), 6);
  j["min_res_u_ohm"] = fixed(r.rep.min_cmd_ohm(), 4);
  j["max_res_u_ohm"] = fixed(r.rep.max_cmd_ohm(), 4);
  j["e2e_rejected"] = {{"wrong_crc", st(can::DecodeStatus::WrongCrc)},
                       {"wrong_sequence", st(can::DecodeStatus::WrongSequence)},
                       {"repeated", st(can::DecodeStatus::Repeated)},
                       {"wrong_length", st(can::DecodeStatus::WrongLength)},
                       {"out_of_range", st(can::DecodeStatus::OutOfRange)}};
  j["e2e_some_lost"] = st(can::DecodeStatus::OkSomeLost);
  Json faults = Json::object();
  for (int b = 0; b < kFaultBitCount; ++b) {
    faults[fault_bit_name(b)] = {{"events", c.fault_events[static_cast<size_t>(b)]},
                                 {"cycles", c.fault_cycles[static_cast<size_t>(b)]}};
  }
  j["faults"] = std::move(faults);
  j["safe_entries"] = c.safe_entries;
  j["recoveries"] = c.recoveries;
  j["guard_trips"] = c.guard_trips;
  j["actuator_reports"] = c.actuator_reports;
  j["actuator_mismatches"] = c.actuator_mismatches;
  j["foreign_frames"] = c.foreign_frames;
  j["stalls"] = r.stall.stalls();
  j["longest_stall_s"] = fixed(static_cast<double>(r.stall.longest_ns()) / 1e9, 3);
  j["safe_damping_cycles"] = c.safe_damping_cycles;
  j["samples_used"] = c.samples_used;
  j["samples_rejected"] = c.samples_rejected;
  j["requests_accepted"] = c.requests_accepted;
  j["requests_rejected"] = c.requests_rejected;
  j["step_resends"] = r.step_resends();
  j["steps_without_sample"] = r.steps_without_sample();
  j["plant_restarts"] = nc.plant_restarts;
  j["heartbeat_losses"] = nc.heartbeat_losses;
  j["csv_rows"] = tel.rows_written();
  j["csv_rows_dropped"] = tel.rows_dropped();
  j["telemetry_write_errors"] = tel.write_errors();
  j["state_file_write_failures"] = r.saver != nullptr ? r.saver->failures() : 0;
  j["bus_rx_dropped"] = bc.rx_dropped;
  j["bus_tx_queue_full"] = bc.tx_queue_full;
  j["bus_tx_errors"] = bc.tx_errors;
  j["wall_s"] = fixed(wall_s, 3);
  j["physics"] = truth_effects(model_params(o.params));  // the model's effects; [] = the paper's
  j["time_jumps_ahead"] = c.time_jumps_ahead;         // sample times ahead by more than the window
  j["time_rereferences"] = c.time_rereferences;       // of those, clocks confirmed as the new reference
  j["samples_not_reported"] = r.rep.samples_not_reported();  // rejected: not in final_* nor the CSV
  j["law"] = to_string(r.ctl.law());
  j["mintime_plans"] = c.mintime_plans;
  j["mintime_replans"] = c.mintime_replans;
  j["mintime_plan_failures"] = c.mintime_plan_failures;
  j["law_requests_refused"] = c.law_requests_refused;  // law changes alone during a maneuver
  j["estimator_state"] = can::to_string(estimator_mode(r.last_out));
  j["step_resyncs"] = r.step_resyncs();
  j["ed_scale_corrections"] = r.ctl.mintime().corrections();  // the minimum-time law's model corrections
  j["ed_scale"] = r.ctl.mintime().ed_scale();                 // the ED scale k its law uses (1: the model)
  j["ed_scale_estimate"] = r.ctl.mintime().ed_scale_estimate();  // the last estimate of k
  if (!o.lockstep && r.sample_age.count() > 0) {
    // Real time: the newest sample's age in the plant's clock as each setpoint went out, in
    // simulation seconds (the latency the minimum-time law predicts over).
    const auto sim_s = [&](int64_t ns) { return fixed(static_cast<double>(ns) * 1e-9 * o.time_scale, 3); };
    j["sample_age_s"] = Json{{"p50", sim_s(r.sample_age.quantile_ns(0.5))},
                             {"p99", sim_s(r.sample_age.quantile_ns(0.99))},
                             {"max", sim_s(r.sample_age.max_ns())}};
  }
  if (r.ctl.estimator_enabled()) {  // only with estimator.enabled = 1: otherwise as before
    Json e = {{"coast_s", fixed(c.coast_s, 3)},
              {"coast_cycles", c.coast_cycles},
              {"fdi_safe_entries", c.fdi_safe_entries},
              {"estimator_restarts", c.estimator_restarts},
              {"isolations", r.ctl.fdi().counters().isolations},
              {"fdi_recoveries", r.ctl.fdi().counters().recoveries},
              {"estimator_rewinds", c.estimator_rewinds},
              {"switch_times_known", c.switch_times_known}};
    if (const Estimator* est = r.ctl.estimator()) {
      const EstimatorState x = est->state();
      e["theta_deg"] = fixed(rad_to_deg(x.theta_rad), 6);
      e["sigma_theta_deg"] = fixed(rad_to_deg(est->sigma_theta_rad()), 6);
      e["bias_deg"] = fixed(rad_to_deg(x.bias_rad), 6);
      e["res_i_ohm"] = fixed(x.res_i_ohm, 4);
      e["updates"] = est->counters().updates;
      e["gated"] = est->counters().gated;
      if (est->torque_scale_estimated()) {  // only with estimator.torque_scale = 1
        e["torque_scale"] = fixed(x.torque_scale, 6);
        e["sigma_torque_scale"] = fixed(est->sigma_torque_scale(), 6);
      }
    }
    j["estimator"] = std::move(e);
  }
  if (o.keys.any()) {  // only with --key-file: the summary without keys is as before
    const can::secoc::VerifierCounters& ac = r.node.auth_counters();
    Json rej = Json::object();
    for (std::size_t i = 0; i < can::secoc::kRejectCount; ++i) {
      rej[std::string(can::secoc::to_string(static_cast<can::secoc::Reject>(i)))] = ac.rejected[i];
    }
    j["auth"] = {{"signed", r.node.auth_signed()}, {"verified", ac.verified_total()}, {"rejected", std::move(rej)}};
  }
  return j;
}

void print_summary_line(const Runner& r, const TelemetryWriter& tel, double wall_s) {
  const ControllerCounters& c = r.ctl.counters();
  const auto& s = r.node.counters().sensor.by_status;
  auto st = [&s](can::DecodeStatus d) { return s[static_cast<size_t>(d)]; };
  const std::string line = fmt::format(
      "tether-fw summary: reason={} cycles={} slips={} worst_exec_us={:.1f} saturated_s={:.1f} "
      "e2e_rejected{{crc={},sequence={},repeated={},length={},range={}}} "
      "final_mode={} t_s={:.3f} theta_deg={:.4f} target_deg={:.4f} safe_entries={} guard_trips={} "
      "csv_rows={} dropped={} wall_s={:.2f}\n",
      r.stop_reason, c.cycles, r.slips(), static_cast<double>(r.worst_exec()) / 1e3, c.saturated_s,
      st(can::DecodeStatus::WrongCrc), st(can::DecodeStatus::WrongSequence),
      st(can::DecodeStatus::Repeated), st(can::DecodeStatus::WrongLength),
      st(can::DecodeStatus::OutOfRange), mode_name(r.ctl.mode()), r.rep.last_sample_time_s(),
      rad_to_deg(r.rep.last_theta_rad()), rad_to_deg(r.ctl.target_rad()), c.safe_entries,
      c.guard_trips, tel.rows_written(), tel.rows_dropped(), wall_s);
  std::fputs(line.c_str(), stdout);
  if (r.loop && r.loop->spin_ns() > 0) {  // the hybrid wake-up's counters (rate_loop.hpp)
    const LoopStats& ls = r.loop->stats();
    std::fputs(fmt::format("tether-fw spin: spin_us={} spins_early={} spins_late={} spin_cpu_ms={:.3f}\n",
                           r.loop->spin_ns() / 1000, ls.spins_early, ls.spins_late,
                           static_cast<double>(ls.spin_ns_total) / 1e6)
                   .c_str(),
               stdout);
  }
  std::fflush(stdout);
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
  std::string config, mode = "standby";
  double target_deg = 0, wn = 0, zeta = 0;
  std::vector<std::string> sets;
  CLI::App app{"tether-fw: flight controller of the tether-hil rig (Eq. 13 over CAN)", kProgram};
  app.add_option("--bus", o.bus, "bus: vcan0/can0 (SocketCAN), unix:NAME or mem:NAME")
      ->capture_default_str();
  app.add_flag("--lockstep", o.lockstep, "lockstep timing (controller drives the plant)");
  app.add_option("--time-scale", o.time_scale, "simulation seconds per wall second (real time)")
      ->check(cli::FiniteDecimal());
  auto* opt_target =
      app.add_option("--target", target_deg, "target angle theta2f, deg (default controller.target_deg)")
          ->check(cli::FiniteDecimal());
  auto* opt_wn = app.add_option("--wn", wn, "closed-loop natural frequency, rad/s")
                     ->check(cli::FiniteDecimal());
  auto* opt_zeta = app.add_option("--zeta", zeta, "closed-loop damping ratio")
                       ->check(cli::FiniteDecimal());
  std::string law;
  auto* opt_law = app.add_option("--law", law,
                                 "law in MANEUVER: eq13 (the paper's, default controller.law = 0) "
                                 "or mintime (track a minimum-time plan)")
                      ->check(CLI::IsMember({"eq13", "mintime"}));
  app.add_option("--mode", mode, "initial mode after BOOT/STANDBY")
      ->check(CLI::IsMember({"hold", "maneuver", "standby"}));
  app.add_option("--duration-s", o.duration_s, "stop when the sample time reaches this (0: never)")
      ->check(cli::FiniteDecimal());
  app.add_option("--csv", o.csv, "controller telemetry CSV");
  app.add_option("--json-summary", o.json_summary, "write the final summary as JSON here");
  app.add_option("--state-file", o.state_file,
                 "operator state (target, gains, mode): restored at start, saved on change");
  app.add_flag("--rt", o.rt, "SCHED_FIFO + mlockall (warns when not permitted)");
  app.add_option("--rt-priority", o.rt_priority, "SCHED_FIFO priority with --rt (above the plant's 70)")
      ->check(CLI::Range(1, 99));
  auto* opt_cpu = app.add_option("--cpu", o.cpu, "pin the control loop thread to this CPU")
                      ->check(cli::DecimalUnsigned());
  app.add_option("--slice-us", o.slice_us,
                 "real time without --rt: the loop thread's SCHED_OTHER (EEVDF) slice request, us "
                 "(100..100000; 0: the kernel's default)")
      ->check(cli::DecimalUnsigned())
      ->check([](const std::string& v) {  // after the check above: decimal digits only
        return fair_slice_us_error(std::strtoull(v.c_str(), nullptr, 10));
      });
  app.add_option("--spin-us", o.spin_us,
                 "real time: sleep to each deadline minus this many us, then poll the clock to it "
                 "(0: off; default with --rt controller.rt_spin_us where the period is >= 10x it)")
      ->check(cli::DecimalUnsigned())
      ->check(spin_us_range());
  auto* opt_config = app.add_option("--config", config, "TOML parameter file");
  app.add_option("--set", sets, "section.key=value override (repeatable)");
  app.add_option("--step-timeout-s", o.step_timeout_s, "lockstep: wall wait before re-sending SimStep")
      ->check(cli::FiniteDecimal());
  app.add_option("--heartbeat-timeout-s", o.heartbeat_timeout_s, "plant heartbeat timeout, wall seconds")
      ->check(cli::FiniteDecimal());
  uint32_t stale_cycles = 0, recover_cycles = 0;
  auto* opt_stale =
      app.add_option("--stale-cycles", stale_cycles,
                     "= --set safety.stale_cycles=N: cycles without a sample -> stale (default: "
                     "3, and in real time at least 50 ms of wall time)")
          ->check(cli::DecimalUnsigned())
          ->check(CLI::Range(1, 100000));
  auto* opt_recover =
      app.add_option("--recover-cycles", recover_cycles,
                     "= --set safety.recover_cycles=N: healthy samples to leave SAFE")
          ->check(cli::DecimalUnsigned())
          ->check(CLI::Range(1, 100000));
  app.add_option("--key-file", o.key_file,
                 "SecOC keys (mode 0600): verify operator commands and the plant's frames, sign setpoints and SimStep");
  app.add_option("--log-level", o.log_level, "trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  auto fail = [&res](const std::string& m) {
    res.exit_code = cli::kExitUsage;
    res.message = std::string(kProgram) + ": error: " + cli::one_line(m);
    return res;
  };
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) {
      res.exit_code = cli::kExitOk;
      res.message = app.help();
      return res;
    }
    return fail(std::string(e.what()) + " (see tether-fw --help)");
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  std::string err;
  if (o.bus.empty()) return fail("--bus: empty bus spec");
  if (!(o.time_scale > 0.0) || o.time_scale > 1e9) return fail("--time-scale must be in (0, 1e9]");
  if (o.duration_s < 0.0 || o.duration_s > kWireSimTimeMax_s)
    return fail("--duration-s must be in [0, " + std::to_string(kWireSimTimeMax_s) + "] (the longest SensorTime the wire carries)");
  if (!(o.step_timeout_s >= 0.001 && o.step_timeout_s <= 60.0)) {
    return fail("--step-timeout-s must be in [0.001, 60]");
  }
  if (!(o.heartbeat_timeout_s >= 1.0 && o.heartbeat_timeout_s <= 3600.0)) {
    return fail("--heartbeat-timeout-s must be in [1, 3600]");
  }
  if (!parse_mode_request(mode.c_str(), o.mode)) return fail("--mode: " + mode);
  if (opt_cpu->count() > 0 && !check_cpu(o.cpu, err)) return fail("--cpu " + std::to_string(o.cpu) + ": " + err);
  if (!o.key_file.empty() && !can::secoc::load_key_file(o.key_file, o.keys, err)) return fail("--key-file: " + err);

  ConfigError ce;
  if (opt_config->count() > 0) {
    if (config.empty()) return fail("--config: empty file name");
    if (!apply_config_file(o.params, config, ce)) return fail(ce.message);
  }
  for (const auto& s : sets) {
    if (!apply_set(o.params, s, ce)) return fail(ce.message);
  }
  if (opt_target->count() > 0 && !set_param(o.params, "controller.target_deg", "--target", target_deg, err)) {
    return fail(err);
  }
  if (opt_wn->count() > 0 && !set_param(o.params, "controller.wn_rad_s", "--wn", wn, err)) {
    return fail(err);
  }
  if (opt_zeta->count() > 0 && !set_param(o.params, "controller.zeta", "--zeta", zeta, err)) {
    return fail(err);
  }
  if (opt_law->count() > 0) o.params.controller.law = law == "mintime" ? 1u : 0u;
  if (opt_stale->count() > 0) o.params.safety.stale_cycles = stale_cycles;
  if (opt_recover->count() > 0) o.params.safety.recover_cycles = recover_cycles;
  if (!o.state_file.empty()) {
    PersistentState ps;
    bool exists = false;
    std::string why;
    struct stat st {};
    if (::stat(o.state_file.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
      return fail("state file '" + o.state_file + "': not a regular file");  // never writable
    }
    if (!read_state_file(o.state_file, ps, exists, why)) {
      // Unreadable or corrupt: not a reason to refuse a restart, but nothing of it is trusted.
    } else if (exists && (!(ps.target_rad > -std::numbers::pi && ps.target_rad <= std::numbers::pi) ||
                          !check_gains(ps.wn_rad_s, ps.zeta))) {
      why = "state file '" + o.state_file + "': target or gains out of range";
    } else if (exists) {
      o.params.controller.target_deg = rad_to_deg(ps.target_rad);
      o.params.controller.wn_rad_s = ps.wn_rad_s;
      o.params.controller.zeta = ps.zeta;
      o.params.controller.law = static_cast<uint32_t>(ps.law);
      o.mode = ps.mode;
      o.state_auto_safe = ps.auto_safe && ps.mode != ModeRequest::Safe;
      o.state_restored = true;
    }
    if (!why.empty()) {
      o.mode = ModeRequest::Standby;
      o.state_warning = cli::one_line(why + " (not used: starting in STANDBY)");
    }
  }
  if (!validate(o.params, ce)) return fail(ce.message);
  const Physics ph = model_physics(o.params);  // the controller's model (model.*), not the truth
  const TargetCheck tc = check_target(ph, deg_to_rad(o.params.controller.target_deg));
  if (!tc.ok) {
    return fail(fmt::format("target {:.4g} deg: {}", o.params.controller.target_deg, tc.reason));
  }
  if (!check_gains(o.params.controller.wn_rad_s, o.params.controller.zeta)) {
    return fail("gains out of range");
  }
  if (!o.lockstep) {
    const int64_t period_ns = loop_period_ns(o.params.controller.period_s, o.time_scale);
    if (period_ns == 0) return fail("controller.period_s / --time-scale is not a usable loop period (>= 1 us)");
    o.spin_ns = choose_spin_ns(period_ns, o.rt, o.spin_us, o.params.controller.rt_spin_us);
    if (o.spin_ns >= period_ns) {
      return fail(fmt::format("--spin-us {}: not shorter than the loop period ({} us)", o.spin_ns / 1000,
                              period_ns / 1000));
    }
  }
  if (o.lockstep && o.params.controller.period_s > 1048.0) {
    return fail("--lockstep: controller.period_s above the SimStep frame's 1048 s");
  }
  if (o.lockstep && !check_lockstep_period(o.params.controller.period_s, err)) {
    return fail("--lockstep: " + err);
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
    cli::print_error(kProgram, ob.error);
    return cli::kExitIo;
  }
  auto tel = std::make_unique<TelemetryWriter>();
  std::string err;
  if (!o.csv.empty() && !tel->open(o.csv, o.lockstep, err)) {
    cli::print_error(kProgram, err);
    return cli::kExitIo;
  }
  if (!o.json_summary.empty()) {
    // Checked now, so that a run never ends without the summary it was asked for.
    std::FILE* probe = std::fopen(o.json_summary.c_str(), "w");
    if (probe == nullptr) {
      cli::print_error(kProgram, "cannot open --json-summary '" + o.json_summary + "'");
      return cli::kExitIo;
    }
    std::fclose(probe);
  }
  const Physics ph = model_physics(o.params);  // the controller's model (model.*), not the truth
  Controller ctl(ph, o.limits, o.mode, o.state_auto_safe);
  if (!o.state_warning.empty()) log->warn("{}", o.state_warning);
  NodeConfig nc;
  nc.heartbeat_timeout_ns = static_cast<int64_t>(o.heartbeat_timeout_s * 1e9);
  nc.e2e_timeout_cycles = o.limits.stale_cycles;
  nc.keys = o.keys;
  nc.freshness_offset_ns = can::secoc::wall_minus_monotonic_ns();
  auto node = std::make_unique<FwNode>(nc, start_ns);
  if (o.keys.any()) {
    log->info("--key-file {}: operator commands and the plant's sensor frames, telemetry, digest and "
              "heartbeat verified; setpoints and SimStep signed", o.key_file);
  } else {
    log->warn("no --key-file: frames are not authenticated (anyone on the bus can command the tether)");
  }
  if (!ob.bus->set_filters(o.keys.any() ? FwNode::rx_filters_with_auth() : FwNode::rx_filters())) {
    log->warn("bus {}: receive filters refused, reading all frames", o.bus);
  }
  can::BusPump pump(*ob.bus);
  log->info("bus {} target {:.4f} deg (Res_u* {:.2f} Ohm) wn {} zeta {} initial mode {}", o.bus,
            o.params.controller.target_deg, ctl.target_res_u_ohm(), ctl.wn_rad_s(), ctl.zeta(),
            can::to_string(to_wire(o.mode)));
  log->info("law {} (controller.law {}; mintime: plan authority {}, tracking wn {} rad/s, "
            "re-plan beyond {} deg)",
            to_string(ctl.law()), o.params.controller.law, o.params.controller.plan_authority,
            o.params.controller.track_wn_rad_s, o.params.controller.replan_deg);
  {
    std::string effects;
    for (const std::string& e : truth_effects(ph.params())) effects += (effects.empty() ? "" : ", ") + e;
    log->info("physics: model (the controller's model.* parameters; {} differ from the truth); "
              "effects in the model: {}", model_mismatch(o.params).size(),
              effects.empty() ? "none (Eq. 13 on the paper's Eq. 9/10)" : effects);
  }
  log->info("faults: stale after {} cycles, recover after {}, actuator mismatch after {}",
            o.limits.stale_cycles, o.limits.recover_cycles, o.limits.actuator_mismatch_cycles);
  Runner run{o, ctl, *node, pump, *tel, *log, stop, start_ns};
  Runner* r = &run;
  StateSaver saver;
  if (!o.state_file.empty()) {
    saver.start(o.state_file);
    r->posted = snapshot(ctl);
    saver.post(r->posted);
    r->saver = &saver;
    if (o.state_restored) {
      log->info("state file {}: resumed target {:.4f} deg, wn {}, zeta {}, law {}, mode {}{}",
                o.state_file, rad_to_deg(ctl.target_rad()), ctl.wn_rad_s(), ctl.zeta(),
                to_string(ctl.law()),
                can::to_string(to_wire(o.mode)), o.state_auto_safe ? " (in auto SAFE)" : "");
    }
  }
  // The loop thread last: the writer, saver and logging threads started above keep
  // SCHED_OTHER and every CPU (below the loop threads of both processes).
  if (o.rt) {
    std::string w;
    if (apply_realtime(o.rt_priority, w, o.cpu)) {
      log->info("--rt: SCHED_FIFO priority {}, mlockall, stack and heap pre-faulted{}", o.rt_priority,
                o.cpu >= 0 ? fmt::format(", pinned to CPU {}", o.cpu) : std::string());
    } else {
      log->warn("--rt: {}", w);
    }
  } else if (o.cpu >= 0) {
    RealtimeRequest pin;
    pin.cpu = o.cpu;
    if (const RealtimeResult pr = tether::apply_realtime(pin); !pr.warning.empty()) log->warn("--cpu: {}", pr.warning);
  }
  // Real time, also without --rt: the loop thread's sleeps end on time, not up to the default
  // 50 us timer slack late (unprivileged, this thread only; --rt sets it too).
  if (!o.lockstep) prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  // Real time without --rt: a short slice, so that the wake-up preempts (unprivileged).
  if (!o.lockstep && !o.rt && o.slice_us > 0) {
    RealtimeRequest sl;
    sl.fair_slice_ns = o.slice_us * 1000;
    if (const RealtimeResult sr = tether::apply_realtime(sl); !sr.warning.empty()) {
      log->warn("--slice-us: {}", sr.warning);
    } else {
      log->info("loop thread: SCHED_OTHER slice {} us", o.slice_us);
    }
  }
  r->loop_slice_ns = current_fair_slice_ns();
  r->heartbeat(start_ns);
  if (o.lockstep) {
    r->run_lockstep();
  } else {
    r->run_realtime();
  }
  const double wall_s = static_cast<double>(monotonic_now_ns() - start_ns) / 1e9;
  tel->close();  // the telemetry's write errors are final once its writer has stopped
  saver.stop();
  if (saver.failures() > 0) {
    log->error("state file {}: {} write attempts failed{} (last: {})", o.state_file,
               saver.failures(), saver.unsaved() ? ", the last state is not saved" : "",
               saver.last_error());
  }
  print_summary_line(*r, *tel, wall_s);
  if (o.keys.any()) {
    const can::secoc::VerifierCounters& ac = node->auth_counters();
    log->info("auth: signed {} verified {} rejected bad_mac={} stale_freshness={} missing_auth={} no_key={} "
              "unpaired_auth={}",
              node->auth_signed(), ac.verified_total(), ac.count(can::secoc::Reject::BadMac),
              ac.count(can::secoc::Reject::StaleFreshness), ac.count(can::secoc::Reject::MissingAuth),
              ac.count(can::secoc::Reject::NoKey), ac.count(can::secoc::Reject::UnpairedAuth));
  }
  int rc = cli::kExitOk;
  if (!o.json_summary.empty() &&
      !write_json_file(o.json_summary, summary_json(*r, o, *ob.bus, *tel, wall_s), err)) {
    cli::print_error(kProgram, err);
    rc = cli::kExitIo;
  }
  if (tel->write_errors() > 0) {
    cli::print_error(kProgram, fmt::format("--csv '{}': {} write errors ({}); the telemetry is incomplete",
                                           o.csv, tel->write_errors(), tel->first_error()));
    rc = cli::kExitIo;
  }
  if (!r->config_mismatch.empty()) {
    cli::print_error(kProgram, "configuration differs from the plant's: " + r->config_mismatch);
    rc = cli::kExitUsage;
  }
  log->info("stopped ({})", r->stop_reason);
  log->flush();
  spdlog::shutdown();
  return rc;
}

}  // namespace tether::fw
