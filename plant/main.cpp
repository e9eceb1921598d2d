// tether-plant: the plant emulator process. Wires the bus (one can::BusPump), the clock, files
// and logging to PlantNode (plant/plant_node.hpp); all behaviour lives there. The process
// protocol (real time and lockstep) is described in docs/rig.md.
//
// Outputs: --csv (one row per sample instant, the plant's truth; ctl_mode is the controller's
// mode as can::to_string names it, "none" before its first complete status), --bus-log (candump
// -l lines of every frame sent and received), --json-summary (one JSON object, keys below in
// run()), and a one-line "tether-plant: summary: ..." on stdout. Errors are one line
// "tether-plant: error: ..." on stderr; exit 0 ok, 1 I/O or bus failure, 2 usage or config.
#include <CLI/CLI.hpp>
#include <spdlog/async.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

#include "can/bus/bus.hpp"
#include "can/bus/candump_log.hpp"
#include "can/bus/pump.hpp"
#include "can/codec/catalogue.hpp"
#include "common/cli_error.hpp"
#include "common/cli_number.hpp"
#include "common/config.hpp"
#include "common/json.hpp"
#include "common/realtime.hpp"
#include "plant/line_writer.hpp"
#include "plant/plant_node.hpp"
#include "plant/backlog_gate.hpp"

namespace {

using namespace tether;

constexpr const char* kProgram = "tether-plant";
// The latest simulation time a SensorTime frame carries (catalogue.hpp): --duration-s stays below.
constexpr double kWireSimTimeMax_s =
    can::frame_spec(can::FrameId::SensorTime).signals[can::signal_index(can::FrameId::SensorTime, "sim_time_s")].max;

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_signal(int sig) { g_stop_signal = sig; }

int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
int64_t mono_ns() { return clock_ns(CLOCK_MONOTONIC); }
int64_t real_ns() { return clock_ns(CLOCK_REALTIME); }

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

// The printed name of a controller mode (a wire value outside the enumeration: "?").
const char* mode_name(can::ControllerMode m) {
  const char* n = can::to_string(m);
  return n != nullptr ? n : "?";
}

// Appends printf-formatted text to out, whatever its length.
[[gnu::format(printf, 2, 3)]] void append_format(std::string& out, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  va_list ap2;
  va_copy(ap2, ap);
  const int n = std::vsnprintf(nullptr, 0, fmt, ap);
  va_end(ap);
  if (n > 0) {
    const std::size_t at = out.size();
    out.resize(at + static_cast<std::size_t>(n) + 1);
    std::vsnprintf(out.data() + at, static_cast<std::size_t>(n) + 1, fmt, ap2);
    out.resize(at + static_cast<std::size_t>(n));
  }
  va_end(ap2);
}

constexpr const char* kCsvHeader =
    "t_s,sample,theta_deg,rate_rad_s,sensed_theta_deg,sensed_rate_rad_s,res_applied_ohm,"
    "open_circuit,res_commanded_ohm,setpoint_lost,current_A,emf_V,power_W,sensor_fault,"
    "actuator_fault,published,ctl_mode,ctl_target_deg,tether_K,res_i_ohm,bank_K,bank_power_W,"
    "bank_derated\n";

void append_csv_row(std::string& out, const plant::TelemetryRow& r, const plant::ControllerView& c) {
  append_format(out, "%.3f,%llu,%.9f,%.9e,%.9f,%.9e,%.4f,%d,%.4f,%d,%.6e,%.6e,%.6e,%s,%s,%d,%s,%.6f,%.4f,%.6f,%.4f,%.4f,%d\n", r.t_s,
                static_cast<unsigned long long>(r.sample), r.theta_rad * kRadToDeg, r.rate_rad_s,
                r.sensed_theta_rad * kRadToDeg, r.sensed_rate_rad_s, r.res_applied_ohm, r.open_circuit ? 1 : 0,
                r.res_commanded_ohm, r.setpoint_lost ? 1 : 0, r.current_A, r.emf_V, r.power_W,
                plant::to_string(r.sensor_fault), plant::to_string(r.actuator_fault), r.published ? 1 : 0,
                c.have_status ? mode_name(c.mode) : "none", c.have_status ? c.target_rad * kRadToDeg : std::nan(""),
                r.tether_K, r.res_i_ohm, r.bank_K, r.bank_power_W, r.bank_derated ? 1 : 0);
}

// True when `path` names a file this process can create or overwrite: not empty, not a
// directory, and its parent directory exists and is writable. Nothing is created.
bool output_path_usable(const std::string& path, std::string& why) {
  if (path.empty()) {
    why = "empty file name";
    return false;
  }
  struct stat st{};
  if (::stat(path.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) {
      why = path + " is a directory";
      return false;
    }
    if (::access(path.c_str(), W_OK) != 0) {
      why = "cannot write " + path + ": " + std::strerror(errno);
      return false;
    }
    return true;
  }
  if (errno != ENOENT) {
    why = "cannot write " + path + ": " + std::strerror(errno);
    return false;
  }
  if (path.back() == '/') {
    why = path + " names a directory";
    return false;
  }
  const std::size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    why = "cannot create " + path + ": directory " + dir + " does not exist";
    return false;
  }
  if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    why = "cannot create " + path + ": " + std::strerror(errno);
    return false;
  }
  return true;
}

struct Options {
  std::string bus_spec = "vcan0";
  bool lockstep = false;
  double time_scale = 1.0, from_deg = -82.82, duration_s = 0.0, progress_s = 0.0;
  double rate_deg_s = 0.0;   // --rate-deg-s: initial rate (0: at rest)
  std::vector<plant::ScheduledFault> faults;  // --fault (plant/fault_schedule.hpp)
  std::string csv_path, bus_log_path, json_path, log_level = "info";
  bool rt = false;           // --rt: SCHED_FIFO at rt_priority + locked, pre-faulted memory
  int rt_priority = 70;      // below tether-fw's default 80: the controller preempts the plant
  int cpu = -1;              // --cpu N: the loop thread pinned to CPU N
  std::string key_file;      // --key-file: SecOC keys (can/codec/secoc.hpp)
  can::secoc::KeySet keys;
  Params params;
};

// Parses the command line and the parameters into o. Returns -1 to go on, else the exit code
// (0 after --help; 2 after a usage or configuration error, already printed).
int parse(int argc, char** argv, Options& o) {
  CLI::App app{"tether-plant: plant emulator of the electrodynamic tether rig (docs/rig.md)", kProgram};
  app.set_help_flag("-h,--help", "print this help and exit");
  std::string config_path;
  std::vector<std::string> sets;
  app.add_option("--bus", o.bus_spec, "bus: vcan0, can0, unix:NAME or mem:NAME (default vcan0)");
  app.add_flag("--lockstep", o.lockstep, "advance one step per SimStep frame (deterministic)");
  app.add_option("--time-scale", o.time_scale, "simulation seconds per wall second (real time)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(1e-3, 1e7));
  app.add_option("--from", o.from_deg, "initial theta2, deg (default -82.82)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(-180.0, 180.0));
  app.add_option("--rate-deg-s", o.rate_deg_s, "initial rate of theta2, deg/s (default 0: at rest)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(-plant::Plant::kInitialRateMaxDegS, plant::Plant::kInitialRateMaxDegS));
  std::vector<std::string> fault_specs;
  app.add_option("--fault", fault_specs,
                 "fault at a simulation time, KIND[:VALUE]@START_S[+DURATION_S] (repeatable; "
                 "kinds as tether-fault's; plant/fault_schedule.hpp)");
  app.add_option("--duration-s", o.duration_s, "stop after this much simulation time (0: never)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(0.0, kWireSimTimeMax_s));
  app.add_option("--csv", o.csv_path, "telemetry CSV (the plant's truth)");
  app.add_option("--bus-log", o.bus_log_path, "candump -l log of every frame sent and received");
  app.add_option("--json-summary", o.json_path, "write the final summary as a JSON object");
  CLI::Option* config_opt = app.add_option("--config", config_path, "TOML parameter file");
  app.add_option("--set", sets, "parameter override section.key=value (repeatable)");
  app.add_option("--progress-s", o.progress_s, "print a progress line every N wall seconds (0: off)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(0.0, 3600.0));
  app.add_option("--log-level", o.log_level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}));
  app.add_option("--key-file", o.key_file, "SecOC keys (mode 0600): verify setpoints, SimStep and FaultInject; sign sensor, telemetry, digest, heartbeat");
  app.add_flag("--rt", o.rt, "SCHED_FIFO + mlockall for the loop thread (warns when not permitted)");
  app.add_option("--rt-priority", o.rt_priority, "SCHED_FIFO priority with --rt (default 70, below tether-fw's 80)")
      ->check(CLI::Range(1, 99));
  CLI::Option* cpu_opt =
      app.add_option("--cpu", o.cpu, "pin the loop thread to this CPU")->check(cli::DecimalUnsigned());
  if (const int rc = cli::parse_or_exit_code(app, argc, argv, kProgram); rc >= 0) return rc;
  if (std::string why; cpu_opt->count() > 0 && !check_cpu(o.cpu, why))
    return cli::usage_error(kProgram, "--cpu " + std::to_string(o.cpu) + ": " + why);

  ConfigError cerr;
  if (config_opt->count() > 0 && config_path.empty()) return cli::usage_error(kProgram, "--config: empty file name");
  if (config_opt->count() > 0 && !apply_config_file(o.params, config_path, cerr))
    return cli::usage_error(kProgram, cerr.message);
  for (const auto& s : sets) {
    if (!apply_set(o.params, s, cerr)) return cli::usage_error(kProgram, cerr.message);
  }
  if (!validate(o.params, cerr)) return cli::usage_error(kProgram, cerr.message);
  for (const std::string& spec : fault_specs) {
    plant::ScheduledFault f;
    if (std::string why; !plant::parse_fault_spec(spec, o.params.actuator.res_u_max_ohm, f, why))
      return cli::usage_error(kProgram, why);
    o.faults.push_back(f);
  }
  if (std::string kerr; !o.key_file.empty() && !can::secoc::load_key_file(o.key_file, o.keys, kerr))
    return cli::usage_error(kProgram, "--key-file: " + kerr);
  // Lockstep steps by the SimStep frame's dt (whole ms); the controller refuses other periods
  // too, so the two never run with step counts that drift apart.
  if (std::string why; o.lockstep && !check_lockstep_period(o.params.controller.period_s, why)) {
    return cli::usage_error(kProgram, "--lockstep: " + why);
  }

  // Output files are checked before anything runs: a bad path fails at start, not at the end.
  for (const auto& [opt_name, path] : {std::pair<const char*, const std::string*>{"--csv", &o.csv_path},
                                       {"--bus-log", &o.bus_log_path},
                                       {"--json-summary", &o.json_path}}) {
    std::string why;
    if (app.count(opt_name) > 0 && !output_path_usable(*path, why))
      return cli::usage_error(kProgram, std::string(opt_name) + ": " + why);
  }
  return -1;
}

// "a, b" or "none (the paper's Eq. 9/10 physics)".
std::string effects_text(const std::vector<std::string>& e) {
  if (e.empty()) return "none (the paper's Eq. 9/10 physics)";
  std::string s;
  for (const std::string& x : e) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// A number for the summary; NaN (no value) is written as null.
double or_nan(bool have, double v) { return have ? v : std::nan(""); }

Json summary_json(const Options& o, const char* reason, const plant::PlantNode& node, const plant::RunStats& stats,
                  const can::Bus& bus, double wall_s, uint64_t tx_errors, uint64_t rx_errors,
                  unsigned long long csv_write_errors, unsigned long long bus_log_write_errors) {
  const auto& c = node.counters();
  const auto& x = node.plant().state().x;
  const auto& ctl = node.controller();
  const auto& act = node.plant().actuator();
  Json rejected = Json::object();
  for (std::size_t fi = 0; fi < can::kFrameCount; ++fi) {
    for (std::size_t si = 0; si < can::kDecodeStatusCount; ++si) {
      if (c.rejected[fi][si] == 0) continue;
      const std::string key = std::string(can::kCatalogue[fi].name) + ":" +
                              std::string(can::to_string(static_cast<can::DecodeStatus>(si)));
      rejected[key] = c.rejected[fi][si];
    }
  }
  const auto& bc = bus.counters();
  Json j;
  j["node"] = "plant";
  j["stop_reason"] = reason;
  j["bus"] = std::string(bus.name());
  j["lockstep"] = o.lockstep;
  j["time_scale"] = o.time_scale;
  j["sim_time_s"] = node.sim_time_s();
  j["wall_s"] = wall_s;
  j["samples"] = c.samples;
  j["samples_published"] = c.samples_published;
  j["samples_skipped"] = c.samples_skipped;
  j["frames_caught_up"] = c.frames_caught_up;
  j["steps"] = c.steps;
  j["steps_republished"] = c.steps_republished;
  j["steps_ignored"] = c.steps_ignored;
  j["final_theta_deg"] = x.theta_rad * kRadToDeg;
  j["final_rate_rad_s"] = x.rate_rad_s;
  j["target_deg"] = or_nan(stats.have_target, stats.target_rad * kRadToDeg);
  j["final_error_deg"] = or_nan(stats.have_target, wrap_angle_rad(x.theta_rad - stats.target_rad) * kRadToDeg);
  j["settle_time_s"] = or_nan(stats.have_target, stats.settle.settle_time_s());
  j["min_res_u_ohm"] = or_nan(stats.have_res, stats.min_res_applied_ohm);
  j["max_res_u_ohm"] = or_nan(stats.have_res, stats.max_res_applied_ohm);
  j["cycle_slips"] = ctl.cycle_slips;
  j["controller_mode"] = ctl.have_status ? mode_name(ctl.mode) : "none";
  j["controller_restarts_seen"] = ctl.restarts_seen;
  j["setpoints"] = c.setpoints;
  j["setpoints_rejected"] = c.setpoints_rejected;
  j["setpoints_clamped"] = act.clamped;
  j["setpoint_loss_events"] = act.loss_events;
  j["faults_applied"] = c.faults_applied;
  j["faults_cleared"] = c.faults_cleared;
  j["faults_rejected"] = c.faults_rejected;
  j["faults_scheduled"] = c.faults_scheduled;
  j["frames_rejected"] = c.rejected_total;
  j["rejected"] = std::move(rejected);
  j["tx_frames"] = bc.tx_frames;
  j["rx_frames"] = bc.rx_frames;
  j["tx_errors"] = tx_errors;
  j["rx_errors"] = rx_errors;
  j["csv_write_errors"] = csv_write_errors;
  if (node.authenticating()) {  // only with --key-file: the summary without keys is as before
    const can::secoc::VerifierCounters& ac = node.auth_counters();
    Json rej = Json::object();
    for (std::size_t i = 0; i < can::secoc::kRejectCount; ++i)
      rej[std::string(can::secoc::to_string(static_cast<can::secoc::Reject>(i)))] = ac.rejected[i];
    j["auth"] = {{"signed", node.auth_signed()}, {"verified", ac.verified_total()}, {"rejected", std::move(rej)}};
  }
  j["bus_log_write_errors"] = bus_log_write_errors;
  j["physics"] = truth_effects(o.params);  // the truth effects switched on; [] = the paper's
  Json mm = Json::object();  // {"tether.length_m": {"model": 5000, "truth": 5500}}; {} = none
  for (const ModelMismatch& m : model_mismatch(o.params)) {
    mm[std::string(m.truth_key)] = Json{{"model", m.model}, {"truth", m.truth}};
  }
  j["model_mismatch"] = std::move(mm);
  const plant::ThermalExtremes& te = node.thermal_extremes();  // thermal truth (effects 4, 6)
  j["min_tether_temp_K"] = or_nan(te.have, te.min_tether_K);
  j["max_tether_temp_K"] = or_nan(te.have, te.max_tether_K);
  j["min_res_i_ohm"] = or_nan(te.have, te.min_res_i_ohm);
  j["max_res_i_ohm"] = or_nan(te.have, te.max_res_i_ohm);
  j["max_bank_temp_K"] = or_nan(te.have, te.max_bank_K);
  j["max_bank_power_W"] = or_nan(te.have, te.max_bank_power_W);
  j["bank_derated_samples"] = te.derated_samples;
  return j;
}

int run(const Options& o) {
  spdlog::init_thread_pool(1024, 1);
  auto logger = spdlog::create_async<spdlog::sinks::stderr_color_sink_mt>("plant");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("[%H:%M:%S.%e] [plant] [%l] %v");
  spdlog::set_level(spdlog::level::from_str(o.log_level));
  auto fail = [](int rc, const std::string& msg) {
    cli::print_error(kProgram, msg);
    spdlog::shutdown();
    return rc;
  };

  can::OpenResult opened = can::open_bus(o.bus_spec);
  if (!opened.bus) return fail(cli::kExitIo, opened.error);
  can::Bus& bus = *opened.bus;
  std::vector<::can_filter> filters = plant::receive_filters();
  if (o.keys.any()) {
    for (const ::can_filter& f : plant::auth_receive_filters()) filters.push_back(f);
  }
  if (!bus.set_filters(filters)) spdlog::warn("could not set receive filters: {}", bus.last_error());

  plant::LineWriter csv, buslog;
  std::string ioerr;
  if (!o.csv_path.empty()) {
    if (!csv.open(o.csv_path, ioerr)) return fail(cli::kExitIo, ioerr);
    csv.append(kCsvHeader);
  }
  if (!o.bus_log_path.empty() && !buslog.open(o.bus_log_path, ioerr)) return fail(cli::kExitIo, ioerr);
  plant::CandumpLineLog frame_log(buslog, can::candump_channel_name(bus.name()));
  can::BusPump pump(bus, buslog.is_open() ? &frame_log : nullptr);

  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  plant::NodeConfig nc;
  nc.lockstep = o.lockstep;
  nc.time_scale = o.time_scale;
  nc.from_rad = deg_to_rad(o.from_deg);
  nc.from_rate_rad_s = deg_to_rad(o.rate_deg_s);
  nc.faults = o.faults;
  nc.duration_s = o.duration_s;
  nc.keys = o.keys;
  nc.freshness_offset_ns = can::secoc::wall_minus_monotonic_ns();
  plant::PlantNode node(o.params, nc);
  if (o.keys.any()) {
    spdlog::info("--key-file {}: setpoints, SimStep and FaultInject verified; sensor frames, telemetry, "
                 "digest and heartbeat signed", o.key_file);
  } else {
    spdlog::warn("no --key-file: frames are not authenticated (anyone on the bus can command the tether)");
  }
  plant::RunStats stats;

  spdlog::info("physics: truth (orbit.*, tether.*, field.*; the controller's model.* is not used); "
               "effects on: {}", effects_text(truth_effects(o.params)));
  spdlog::info("bus {} mode {} time scale {} from {} deg step {} s sensor period {} s duration {} s", bus.name(),
               o.lockstep ? "lockstep" : "real time", o.time_scale, o.from_deg, o.params.plant.step_s,
               o.params.sensor.period_s, o.duration_s);
  if (o.rate_deg_s != 0.0) spdlog::info("initial rate {} deg/s", o.rate_deg_s);
  for (const plant::ScheduledFault& f : o.faults) spdlog::info("scheduled fault {}", plant::format_fault_spec(f));

  std::string rows_text;
  // The node's frames go out (and into the bus log), its rows into the summary and the CSV.
  // Called after every frame: nothing to do (no clock read) unless the node produced something.
  auto flush_out = [&] {
    if (!node.outbox().empty()) {
      pump.send(node.outbox(), buslog.is_open() ? real_ns() : 0);  // the time is only logged
      node.outbox().clear();
    }
    if (node.rows().empty()) return;
    rows_text.clear();
    for (const plant::TelemetryRow& r : node.rows()) {
      stats.add(r, node.plant().actuator().have_setpoint, node.controller());
      if (csv.is_open()) append_csv_row(rows_text, r, node.controller());
    }
    node.rows().clear();
    if (!rows_text.empty()) csv.append(rows_text);
  };

  const int64_t wall_start = mono_ns();
  int64_t next_progress = wall_start + static_cast<int64_t>(o.progress_s * 1e9);
  auto progress = [&] {
    const auto& c = node.controller();
    const auto& x = node.plant().state().x;
    const auto& a = node.plant().actuator().applied;
    std::fprintf(stderr,
                 "[plant] t=%7.3f h  theta2=%9.3f deg  Res_u=%9.1f ohm%s  mode=%-8s target=%8.3f  slips=%u\n",
                 node.sim_time_s() / 3600.0, x.theta_rad * kRadToDeg, a.res_u_ohm, a.open_circuit ? " (open)" : "",
                 c.have_status ? mode_name(c.mode) : "-", c.have_status ? c.target_rad * kRadToDeg : std::nan(""),
                 c.cycle_slips);
  };

  // The loop thread last: the CSV, bus-log and logging threads started above keep SCHED_OTHER
  // and every CPU (below the loop threads of both processes).
  if (o.rt || o.cpu >= 0) {
    RealtimeRequest rq;
    rq.cpu = o.cpu;
    rq.lock_memory = o.rt;
    rq.fifo_priority = o.rt ? o.rt_priority : 0;
    const RealtimeResult rr = apply_realtime(rq);
    if (!rr.warning.empty()) {
      spdlog::warn("{}: {}", o.rt ? "--rt" : "--cpu", rr.warning);
    } else if (o.rt) {
      spdlog::info("--rt: SCHED_FIFO priority {}, mlockall, stack and heap pre-faulted{}", o.rt_priority,
                   o.cpu >= 0 ? ", pinned to CPU " + std::to_string(o.cpu) : std::string());
    }
  }
  int64_t last_tick_ns = mono_ns();
  node.tick(last_tick_ns);
  flush_out();
  bool bus_closed = false;
  uint64_t rx_errors = 0;
  unsigned error_streak = 0;  // receive errors in a row
  constexpr std::size_t kMaxBurst = 256;
  // Real time: a backlog from the past (the process was stopped) is integrated, not ticked
  // through (plant/backlog_gate.hpp).
  plant::BacklogGate backlog(o.params.sensor.period_s, o.lockstep ? 0.0 : o.time_scale);
  // Lockstep reads the clock once per step: the datagram's wall time serves the tick after it,
  // and the tick's time the next wait (a few microseconds old; only wall-time duties use it).
  int64_t lockstep_now_ns = last_tick_ns;
  while (g_stop_signal == 0 && !node.finished()) {
    const int64_t now_ns = o.lockstep ? lockstep_now_ns : mono_ns();
    const int64_t timeout =
        backlog.wait_ns(now_ns, std::clamp<int64_t>(node.next_deadline_ns() - now_ns, 0, 50'000'000));
    // One clock read per datagram, not per frame: the frames of one batch datagram share its
    // receive timestamp (they were queued together), and so their wall time here. Real time:
    // the node also gets each frame's arrival time, the kernel receive timestamp (CLOCK_REALTIME)
    // moved onto the monotonic clock, so that frames queued while the process was stopped act
    // at the times they arrived (plant/plant_node.hpp, "Arrival times").
    bool have_rx_ns = false;
    int64_t rx_stamp_ns = 0, rx_wall_ns = 0, rx_arrival_ns = 0;
    const can::BusStatus st = pump.receive(
        timeout,
        [&](const can::RxFrame& rx) {
          if (!have_rx_ns || rx.timestamp_ns != rx_stamp_ns) {
            have_rx_ns = true;
            rx_stamp_ns = rx.timestamp_ns;
            rx_wall_ns = mono_ns();
            if (!o.lockstep) {
              const int64_t real_minus_mono_ns = real_ns() - rx_wall_ns;
              rx_arrival_ns = std::min(rx_wall_ns, rx.timestamp_ns - real_minus_mono_ns);
            }
          }
          if (o.lockstep) {
            node.on_frame(rx.frame, rx_wall_ns);
          } else {
            node.on_frame(rx.frame, rx_wall_ns, rx_arrival_ns);
          }
          flush_out();
        },
        kMaxBurst);
    if (st == can::BusStatus::Closed) {
      spdlog::error("bus closed: {}", bus.last_error());
      bus_closed = true;
      break;
    }
    if (st == can::BusStatus::Error) {
      // Transient (e.g. the interface went down): ride it out, saying so once per streak, and
      // back off (1 ms doubling to 100 ms) while errors come back to back.
      ++rx_errors;
      if (error_streak++ == 0) spdlog::warn("bus receive error, riding it out: {}", bus.last_error());
      const auto backoff_ns = static_cast<long>(std::min<int64_t>(int64_t{1'000'000} << std::min(error_streak - 1, 7u), 100'000'000));
      const timespec ts{0, backoff_ns};
      if (error_streak > 1) nanosleep(&ts, nullptr);
    } else if (error_streak > 0) {
      spdlog::info("bus receive errors over ({} in a row)", error_streak);
      error_streak = 0;
    }
    const int64_t t = o.lockstep && have_rx_ns ? rx_wall_ns : mono_ns();
    lockstep_now_ns = t;
    // Real time, the burst cut by kMaxBurst with frames still queued: the clock duties run only
    // up to the last frame's arrival, so that the frames behind it still act at their times.
    // While those frames are older than BacklogGate's lag the plant is catching up on an
    // interval it missed: the frames themselves advance it (PlantNode::on_frame) and no tick
    // runs until the backlog is read (plant/backlog_gate.hpp); the first tick after it
    // publishes the current sample.
    const bool more_queued = st == can::BusStatus::Ok && have_rx_ns && !o.lockstep;
    if (backlog.may_tick(t, have_rx_ns && !o.lockstep, rx_arrival_ns)) {
      last_tick_ns = std::max(last_tick_ns, more_queued ? std::min(t, rx_arrival_ns) : t);
      node.tick(last_tick_ns);
    }
    flush_out();
    if (o.progress_s > 0 && t >= next_progress) {
      progress();
      next_progress = t + static_cast<int64_t>(o.progress_s * 1e9);
    }
  }
  const double wall_s = static_cast<double>(mono_ns() - wall_start) * 1e-9;
  if (o.progress_s > 0) progress();

  // The writers' error counts are final once their threads have stopped.
  csv.close();
  buslog.close();
  const uint64_t tx_errors = pump.counters().tx_failed;
  const char* reason = g_stop_signal == SIGINT    ? "SIGINT"
                       : g_stop_signal == SIGTERM ? "SIGTERM"
                       : bus_closed               ? "bus closed"
                                                  : "duration reached";
  Json js = summary_json(o, reason, node, stats, bus, wall_s, tx_errors, rx_errors, csv.write_errors(),
                         buslog.write_errors());
  js["bursts_caught_up"] = backlog.backlog_passes();

  const auto& c = node.counters();
  const auto& x = node.plant().state().x;
  std::printf(
      "tether-plant: summary: stop=%s t=%.1f s samples=%llu theta2=%.4f deg target=%.4f deg "
      "error=%.4f deg Res_u=[%.1f, %.1f] ohm setpoints=%llu rejected_frames=%llu wall=%.2f s\n",
      reason, node.sim_time_s(), static_cast<unsigned long long>(c.samples), x.theta_rad * kRadToDeg,
      or_nan(stats.have_target, stats.target_rad * kRadToDeg),
      or_nan(stats.have_target, wrap_angle_rad(x.theta_rad - stats.target_rad) * kRadToDeg),
      or_nan(stats.have_res, stats.min_res_applied_ohm), or_nan(stats.have_res, stats.max_res_applied_ohm),
      static_cast<unsigned long long>(c.setpoints), static_cast<unsigned long long>(c.rejected_total), wall_s);
  std::fflush(stdout);
  int rc = bus_closed ? cli::kExitIo : cli::kExitOk;
  if (!o.json_path.empty()) {
    std::string err;
    if (!write_json_file(o.json_path, js, err)) {
      cli::print_error(kProgram, err);
      rc = cli::kExitIo;
    }
  }
  if (csv.write_errors() > 0 || buslog.write_errors() > 0) {
    cli::print_error(kProgram, "write errors in the CSV or bus log");
    rc = cli::kExitIo;
  }
  spdlog::info("stopped ({}): {} samples, {} frames rejected, tx errors {}", reason, c.samples, c.rejected_total,
               tx_errors);
  spdlog::shutdown();
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (const int rc = parse(argc, argv, o); rc >= 0) return rc;
  return run(o);
}
