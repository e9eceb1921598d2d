// tether-plant: the plant emulator process. Wires the bus, the clock, files and logging to
// PlantNode (plant/plant_node.hpp); all behaviour lives there.
#include <CLI/CLI.hpp>
#include <spdlog/async.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <utility>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

#include "can/bus/bus.hpp"
#include "can/bus/candump_log.hpp"
#include "common/cli_number.hpp"
#include "common/config.hpp"
#include "plant/line_writer.hpp"
#include "plant/plant_node.hpp"

namespace {

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_signal(int sig) { g_stop_signal = sig; }

int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
int64_t mono_ns() { return clock_ns(CLOCK_MONOTONIC); }
int64_t real_ns() { return clock_ns(CLOCK_REALTIME); }

const char* mode_name(tether::can::ControllerMode m) {
  using M = tether::can::ControllerMode;
  switch (m) {
    case M::Boot: return "INIT";
    case M::Standby: return "STANDBY";
    case M::Hold: return "HOLD";
    case M::Maneuver: return "MANEUVER";
    case M::Safe: return "SAFE";
  }
  return "?";
}

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

std::string csv_row(const tether::plant::TelemetryRow& r, const tether::plant::ControllerView& c) {
  char buf[512];
  const int n = std::snprintf(
      buf, sizeof buf,
      "%.3f,%llu,%.9f,%.9e,%.9f,%.9e,%.4f,%d,%.4f,%d,%.6e,%.6e,%.6e,%s,%s,%d,%s,%.6f\n", r.t_s,
      static_cast<unsigned long long>(r.sample), r.theta_rad * kRadToDeg, r.rate_rad_s,
      r.sensed_theta_rad * kRadToDeg, r.sensed_rate_rad_s, r.res_applied_ohm,
      r.open_circuit ? 1 : 0, r.res_commanded_ohm, r.setpoint_lost ? 1 : 0, r.current_A, r.emf_V,
      r.power_W, tether::plant::to_string(r.sensor_fault),
      tether::plant::to_string(r.actuator_fault), r.published ? 1 : 0,
      c.have_status ? mode_name(c.mode) : "NONE", c.have_status ? c.target_rad * kRadToDeg : std::nan(""));
  return std::string(buf, static_cast<std::size_t>(std::max(0, std::min(n, 511))));
}

constexpr const char* kCsvHeader =
    "t_s,sample,theta_deg,rate_rad_s,sensed_theta_deg,sensed_rate_rad_s,res_applied_ohm,"
    "open_circuit,res_commanded_ohm,setpoint_lost,current_A,emf_V,power_W,sensor_fault,"
    "actuator_fault,published,ctl_mode,ctl_target_deg\n";

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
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

}  // namespace

int main(int argc, char** argv) {
  using namespace tether;
  CLI::App app{"tether-plant: plant emulator of the electrodynamic tether rig (RIG.md)"};
  app.set_help_flag("-h,--help", "print this help and exit");
  std::string bus_spec = "vcan0";
  bool lockstep = false;
  double time_scale = 1.0, from_deg = -82.82, duration_s = 0.0, progress_s = 0.0;
  std::string csv_path, bus_log_path, json_path, config_path, log_level = "info";
  std::vector<std::string> sets;
  app.add_option("--bus", bus_spec, "bus: vcan0, can0, unix:NAME or mem:NAME (default vcan0)");
  app.add_flag("--lockstep", lockstep, "advance one step per SimStep frame (deterministic)");
  app.add_option("--time-scale", time_scale, "simulation seconds per wall second (real time)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(1e-3, 1e7));
  app.add_option("--from", from_deg, "initial theta2, deg, at rest (default -82.82)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(-180.0, 180.0));
  app.add_option("--duration-s", duration_s, "stop after this much simulation time (0: never)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(0.0, 1e9));
  app.add_option("--csv", csv_path, "telemetry CSV (the plant's truth)");
  app.add_option("--bus-log", bus_log_path, "candump -l log of every frame sent and received");
  app.add_option("--json-summary", json_path, "write the final summary as a JSON object");
  CLI::Option* config_opt = app.add_option("--config", config_path, "TOML parameter file");
  app.add_option("--set", sets, "parameter override section.key=value (repeatable)");
  app.add_option("--progress-s", progress_s, "print a progress line every N wall seconds (0: off)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(0.0, 3600.0));
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}));
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const CLI::ParseError& e) {
    std::string msg = e.what();
    std::replace(msg.begin(), msg.end(), '\n', ' ');
    std::fprintf(stderr, "tether-plant: error: %s\n", msg.c_str());
    return 2;
  }

  Params params;
  ConfigError cerr;
  if (config_opt->count() > 0 && config_path.empty()) {
    std::fprintf(stderr, "tether-plant: error: --config: empty file name\n");
    return 2;
  }
  if (config_opt->count() > 0 && !apply_config_file(params, config_path, cerr)) {
    std::fprintf(stderr, "tether-plant: error: %s\n", cerr.message.c_str());
    return 2;
  }
  for (const auto& s : sets) {
    if (!apply_set(params, s, cerr)) {
      std::fprintf(stderr, "tether-plant: error: %s\n", cerr.message.c_str());
      return 2;
    }
  }
  if (!validate(params, cerr)) {
    std::fprintf(stderr, "tether-plant: error: %s\n", cerr.message.c_str());
    return 2;
  }

  // Output files are checked before anything runs: a bad path fails at start, not at the end.
  for (const auto& [opt_name, path] : {std::pair<const char*, const std::string*>{"--csv", &csv_path},
                                       {"--bus-log", &bus_log_path},
                                       {"--json-summary", &json_path}}) {
    std::string why;
    if (app.count(opt_name) > 0 && !output_path_usable(*path, why)) {
      std::fprintf(stderr, "tether-plant: error: %s: %s\n", opt_name, why.c_str());
      return 2;
    }
  }

  spdlog::init_thread_pool(1024, 1);
  auto logger = spdlog::create_async<spdlog::sinks::stderr_color_sink_mt>("plant");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("[%H:%M:%S.%e] [plant] [%l] %v");
  spdlog::set_level(spdlog::level::from_str(log_level));

  can::OpenResult opened = can::open_bus(bus_spec);
  if (!opened.bus) {
    std::fprintf(stderr, "tether-plant: error: %s\n", opened.error.c_str());
    spdlog::shutdown();
    return 1;
  }
  can::Bus& bus = *opened.bus;
  const std::vector<::can_filter> filters{
      {0x100, CAN_SFF_MASK}, {0x120, CAN_SFF_MASK}, {0x210, CAN_SFF_MASK},
      {0x300, 0x7FC},        {0x710, CAN_SFF_MASK}};
  if (!bus.set_filters(filters)) spdlog::warn("could not set receive filters: {}", bus.last_error());

  plant::LineWriter csv, buslog;
  std::string ioerr;
  if (!csv_path.empty()) {
    if (!csv.open(csv_path, ioerr)) {
      std::fprintf(stderr, "tether-plant: error: %s\n", ioerr.c_str());
      spdlog::shutdown();
      return 1;
    }
    csv.append(kCsvHeader);
  }
  if (!bus_log_path.empty() && !buslog.open(bus_log_path, ioerr)) {
    std::fprintf(stderr, "tether-plant: error: %s\n", ioerr.c_str());
    spdlog::shutdown();
    return 1;
  }
  const std::string channel = can::candump_channel_name(bus.name());

  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  plant::NodeConfig nc;
  nc.lockstep = lockstep;
  nc.time_scale = time_scale;
  nc.from_rad = deg_to_rad(from_deg);
  nc.duration_s = duration_s;
  plant::PlantNode node(params, nc);
  plant::RunStats stats;

  spdlog::info("physics: truth (orbit.*, tether.*, field.*; the controller's model.* is not used)");
  spdlog::info("bus {} mode {} time scale {} from {} deg step {} s sensor period {} s duration {} s",
               bus.name(), lockstep ? "lockstep" : "real time", time_scale, from_deg,
               params.plant.step_s, params.sensor.period_s, duration_s);

  uint64_t tx_errors = 0, rx_errors = 0;
  std::string line;
  auto flush_out = [&] {
    for (const ::can_frame& f : node.outbox()) {
      const can::BusStatus st = bus.send(f);
      if (st != can::BusStatus::Ok) ++tx_errors;
      if (buslog.is_open()) {
        line = can::format_candump_line(real_ns(), channel, f);
        line.push_back('\n');
        buslog.append(line);
      }
    }
    node.outbox().clear();
    for (const plant::TelemetryRow& r : node.rows()) {
      stats.add(r, node.plant().actuator().have_setpoint, node.controller());
      if (csv.is_open()) csv.append(csv_row(r, node.controller()));
    }
    node.rows().clear();
  };

  const int64_t wall_start = mono_ns();
  int64_t next_progress = wall_start + static_cast<int64_t>(progress_s * 1e9);
  auto progress = [&] {
    const auto& c = node.controller();
    const auto& x = node.plant().state().x;
    const auto& a = node.plant().actuator().applied;
    std::fprintf(stderr,
                 "[plant] t=%7.3f h  theta2=%9.3f deg  Res_u=%9.1f ohm%s  mode=%-8s target=%8.3f  slips=%u\n",
                 node.sim_time_s() / 3600.0, x.theta_rad * kRadToDeg, a.res_u_ohm,
                 a.open_circuit ? " (open)" : "", c.have_status ? mode_name(c.mode) : "-",
                 c.have_status ? c.target_rad * kRadToDeg : std::nan(""), c.cycle_slips);
  };

  node.tick(mono_ns());
  flush_out();
  bool bus_closed = false;
  while (g_stop_signal == 0 && !node.finished()) {
    const int64_t now = mono_ns();
    const int64_t timeout = std::clamp<int64_t>(node.next_deadline_ns() - now, 0, 50'000'000);
    can::RxFrame rx{};
    can::BusStatus st = bus.receive(rx, timeout);
    for (int burst = 0; st == can::BusStatus::Ok && burst < 256; ++burst) {
      if (buslog.is_open()) {
        line = can::format_candump_line(rx.timestamp_ns, channel, rx.frame);
        line.push_back('\n');
        buslog.append(line);
      }
      node.on_frame(rx.frame, mono_ns());
      flush_out();
      st = bus.receive(rx, 0);
    }
    if (st == can::BusStatus::Closed) {
      spdlog::error("bus closed: {}", bus.last_error());
      bus_closed = true;
      break;
    }
    if (st == can::BusStatus::Error) ++rx_errors;
    const int64_t t = mono_ns();
    node.tick(t);
    flush_out();
    if (progress_s > 0 && t >= next_progress) {
      progress();
      next_progress = t + static_cast<int64_t>(progress_s * 1e9);
    }
  }
  const double wall_s = static_cast<double>(mono_ns() - wall_start) * 1e-9;
  if (progress_s > 0) progress();

  const auto& c = node.counters();
  const auto& x = node.plant().state().x;
  const auto& ctl = node.controller();
  const auto& act = node.plant().actuator();
  const double final_err_deg =
      stats.have_target ? wrap_angle_rad(x.theta_rad - stats.target_rad) * kRadToDeg : std::nan("");
  const char* reason = g_stop_signal == SIGINT ? "SIGINT" : g_stop_signal == SIGTERM ? "SIGTERM"
                       : bus_closed ? "bus closed" : "duration reached";
  std::string rej;
  for (std::size_t fi = 0; fi < can::kFrameCount; ++fi) {
    for (std::size_t si = 0; si < can::kDecodeStatusCount; ++si) {
      if (c.rejected[fi][si] == 0) continue;
      if (!rej.empty()) rej += ",";
      rej += "\"" + std::string(can::kCatalogue[fi].name) + ":" +
             std::string(can::to_string(static_cast<can::DecodeStatus>(si))) +
             "\":" + std::to_string(c.rejected[fi][si]);
    }
  }
  const auto& bc = bus.counters();
  char js[4096];
  std::snprintf(
      js, sizeof js,
      "{\"node\":\"plant\",\"stop_reason\":\"%s\",\"bus\":\"%s\",\"lockstep\":%s,\"time_scale\":%s,"
      "\"sim_time_s\":%s,\"wall_s\":%s,\"samples\":%llu,\"samples_published\":%llu,"
      "\"samples_skipped\":%llu,\"steps\":%llu,\"steps_republished\":%llu,\"steps_ignored\":%llu,"
      "\"final_theta_deg\":%s,\"final_rate_rad_s\":%s,\"target_deg\":%s,\"final_error_deg\":%s,"
      "\"settle_time_s\":%s,\"min_res_u_ohm\":%s,\"max_res_u_ohm\":%s,\"cycle_slips\":%u,"
      "\"controller_mode\":\"%s\",\"controller_restarts_seen\":%llu,\"setpoints\":%llu,"
      "\"setpoints_rejected\":%llu,\"setpoints_clamped\":%llu,\"setpoint_loss_events\":%llu,"
      "\"faults_applied\":%llu,\"faults_cleared\":%llu,\"faults_rejected\":%llu,"
      "\"frames_rejected\":%llu,\"rejected\":{%s},\"tx_frames\":%llu,\"rx_frames\":%llu,"
      "\"tx_errors\":%llu,\"rx_errors\":%llu,\"csv_write_errors\":%llu}",
      reason, std::string(bus.name()).c_str(), lockstep ? "true" : "false",
      json_number(time_scale).c_str(), json_number(node.sim_time_s()).c_str(),
      json_number(wall_s).c_str(), (unsigned long long)c.samples,
      (unsigned long long)c.samples_published, (unsigned long long)c.samples_skipped,
      (unsigned long long)c.steps, (unsigned long long)c.steps_republished,
      (unsigned long long)c.steps_ignored, json_number(x.theta_rad * kRadToDeg).c_str(),
      json_number(x.rate_rad_s).c_str(),
      json_number(stats.have_target ? stats.target_rad * kRadToDeg : std::nan("")).c_str(),
      json_number(final_err_deg).c_str(),
      json_number(stats.have_target ? stats.last_outside_0p1deg_s : std::nan("")).c_str(),
      json_number(stats.have_res ? stats.min_res_applied_ohm : std::nan("")).c_str(),
      json_number(stats.have_res ? stats.max_res_applied_ohm : std::nan("")).c_str(),
      ctl.cycle_slips, ctl.have_status ? mode_name(ctl.mode) : "NONE",
      (unsigned long long)ctl.restarts_seen, (unsigned long long)c.setpoints,
      (unsigned long long)c.setpoints_rejected, (unsigned long long)act.clamped,
      (unsigned long long)act.loss_events, (unsigned long long)c.faults_applied,
      (unsigned long long)c.faults_cleared, (unsigned long long)c.faults_rejected,
      (unsigned long long)c.rejected_total, rej.c_str(), (unsigned long long)bc.tx_frames,
      (unsigned long long)bc.rx_frames, (unsigned long long)tx_errors,
      (unsigned long long)rx_errors, (unsigned long long)csv.write_errors());

  csv.close();
  buslog.close();
  std::printf(
      "tether-plant: summary: stop=%s t=%.1f s samples=%llu theta2=%.4f deg target=%.4f deg "
      "error=%.4f deg Res_u=[%.1f, %.1f] ohm setpoints=%llu rejected_frames=%llu wall=%.2f s\n",
      reason, node.sim_time_s(), (unsigned long long)c.samples, x.theta_rad * kRadToDeg,
      stats.have_target ? stats.target_rad * kRadToDeg : std::nan(""), final_err_deg,
      stats.have_res ? stats.min_res_applied_ohm : std::nan(""),
      stats.have_res ? stats.max_res_applied_ohm : std::nan(""), (unsigned long long)c.setpoints,
      (unsigned long long)c.rejected_total, wall_s);
  std::fflush(stdout);
  int rc = bus_closed ? 1 : 0;
  if (!json_path.empty()) {
    std::FILE* f = std::fopen(json_path.c_str(), "w");
    if (f == nullptr || std::fprintf(f, "%s\n", js) < 0 || std::fclose(f) != 0) {
      std::fprintf(stderr, "tether-plant: error: cannot write %s: %s\n", json_path.c_str(),
                   std::strerror(errno));
      rc = 1;
    }
  }
  if (csv.write_errors() > 0 || buslog.write_errors() > 0) {
    std::fprintf(stderr, "tether-plant: error: write errors in the CSV or bus log\n");
    rc = 1;
  }
  spdlog::info("stopped ({}): {} samples, {} frames rejected, tx errors {}", reason, c.samples,
               c.rejected_total, tx_errors);
  spdlog::shutdown();
  return rc;
}
