#include "firmware/cmd_app.hpp"

#include <CLI/CLI.hpp>
#include <cmath>
#include <string>

#include "can/bus/bus.hpp"
#include "common/config.hpp"
#include "common/physics.hpp"
#include "firmware/fw_node.hpp"
#include "firmware/rate_loop.hpp"

namespace tether::fw {

namespace {
constexpr uint32_t id_of(can::FrameId f) { return can::frame_spec(f).can_id; }
constexpr uint8_t kHaveAll = 0x7;
}  // namespace

bool StatusListener::handle(const ::can_frame& f, StatusView& out) {
  const uint32_t id = f.can_id;
  if (id == id_of(can::FrameId::HeartbeatController)) {
    can::Heartbeat h;
    if (!can::accepted(can::decode(f, rx_hb_, h))) {
      ++rejected_;
      return false;
    }
    hb_.heartbeat_seen = true;
    hb_.uptime_s = h.uptime_s;
    hb_.state = h.state;
    return false;
  }
  uint8_t cycle = 0;
  uint8_t part = 0;
  if (id == id_of(can::FrameId::ControllerStatus)) {
    can::ControllerStatus m;
    if (!can::accepted(can::decode(f, rx_st_, m))) {
      ++rejected_;
      return false;
    }
    st_ = m;
    cycle = m.cycle_counter;
    part = 1;
  } else if (id == id_of(can::FrameId::ControllerResistance)) {
    can::ControllerResistance m;
    if (!can::accepted(can::decode(f, rx_res_, m))) {
      ++rejected_;
      return false;
    }
    res_ = m;
    cycle = m.cycle_counter;
    part = 2;
  } else if (id == id_of(can::FrameId::ControllerLoop)) {
    can::ControllerLoop m;
    if (!can::accepted(can::decode(f, rx_loop_, m))) {
      ++rejected_;
      return false;
    }
    loop_ = m;
    cycle = m.cycle_counter;
    part = 4;
  } else {
    return false;
  }
  // Keep only parts of the cycle of the frame just received.
  uint8_t have = part;
  if ((have_ & 1) && part != 1 && st_.cycle_counter == cycle) have |= 1;
  if ((have_ & 2) && part != 2 && res_.cycle_counter == cycle) have |= 2;
  if ((have_ & 4) && part != 4 && loop_.cycle_counter == cycle) have |= 4;
  have_ = have;
  if (have_ != kHaveAll) return false;
  have_ = 0;
  out = hb_;
  const auto mode_value = static_cast<uint8_t>(st_.mode);
  out.mode = mode_value <= static_cast<uint8_t>(Mode::Safe) ? static_cast<Mode>(mode_value)
                                                           : Mode::Boot;
  out.target_rad = st_.target_rad;
  out.saturation = static_cast<Saturation>(static_cast<uint8_t>(st_.saturation));
  out.fault_flags = st_.fault_flags;
  out.cycle = cycle;
  out.res_u_cmd_ohm = res_.res_u_cmd_ohm;
  out.res_u_unclamped_ohm = res_.res_u_unclamped_ohm;
  out.cycle_slips = loop_.cycle_slips;
  out.worst_exec_us = loop_.worst_exec_us;
  return true;
}

void format_status(const StatusView& s, bool json, char* buf, size_t size) {
  char faults[96] = "";
  size_t n = 0;
  for (int b = 0; b < kFaultBitCount; ++b) {
    if ((s.fault_flags & (1u << b)) == 0) continue;
    const int w = std::snprintf(faults + n, sizeof faults - n, "%s%s", n ? "," : "",
                                fault_bit_name(b));
    if (w > 0) n += static_cast<size_t>(w);
    if (n >= sizeof faults) break;
  }
  if (json) {
    std::snprintf(buf, size,
                  "{\"mode\": \"%s\", \"target_deg\": %.6f, \"res_u_cmd_ohm\": %.2f, "
                  "\"res_u_unclamped_ohm\": %.0f, \"saturation\": \"%s\", \"fault_flags\": %u, "
                  "\"faults\": \"%s\", \"cycle_slips\": %u, \"worst_exec_us\": %u, "
                  "\"uptime_s\": %u, \"heartbeat_seen\": %s}",
                  to_string(s.mode), rad_to_deg(s.target_rad), s.res_u_cmd_ohm,
                  s.res_u_unclamped_ohm, to_string(s.saturation),
                  static_cast<unsigned>(s.fault_flags), faults, s.cycle_slips, s.worst_exec_us,
                  s.uptime_s, s.heartbeat_seen ? "true" : "false");
  } else {
    std::snprintf(buf, size,
                  "mode=%s target_deg=%.4f res_u_cmd_ohm=%.2f res_u_unclamped_ohm=%.0f "
                  "saturation=%s faults=%s slips=%u worst_exec_us=%u uptime_s=%u",
                  to_string(s.mode), rad_to_deg(s.target_rad), s.res_u_cmd_ohm,
                  s.res_u_unclamped_ohm, to_string(s.saturation), n ? faults : "none",
                  s.cycle_slips, s.worst_exec_us, s.uptime_s);
  }
}

namespace {

struct Cmd {
  can::Bus& bus;
  StatusListener listener;
  StatusView last{};
  bool have = false;
  bool ever = false;

  // Receives for up to wait_ns; true when a new complete status arrived.
  bool poll_status(int64_t wait_ns) {
    const int64_t end = monotonic_now_ns() + wait_ns;
    can::RxFrame rx{};
    bool got = false;
    for (;;) {
      const int64_t now = monotonic_now_ns();
      if (!got && now >= end && wait_ns > 0) return false;
      int64_t left = got ? 0 : end - now;
      if (left < 0) left = 0;
      const can::BusStatus s = bus.receive(rx, left);
      if (s != can::BusStatus::Ok) return got;
      StatusView v;
      if (listener.handle(rx.frame, v)) {
        last = v;
        have = true;
        ever = true;
        got = true;
      }
    }
  }
};

}  // namespace

int run_cmd(int argc, const char* const* argv, const std::atomic<bool>& stop, std::FILE* out,
            std::FILE* err) {
  CLI::App app{"tether-cmd: operator tool for tether-fw", "tether-cmd"};
  std::string bus_spec = "vcan0", timeout = "3", interval = "1", target, wn, zeta, mode;
  bool follow = false, json = false;
  app.add_option("--bus", bus_spec, "bus: vcan0/can0, unix:NAME or mem:NAME")->capture_default_str();
  app.add_option("--timeout-s", timeout, "wall seconds to wait for the controller");
  app.require_subcommand(1);
  auto* status = app.add_subcommand("status", "print the controller status");
  status->add_flag("--follow", follow, "keep printing (Ctrl-C ends)");
  status->add_flag("--json", json, "one JSON object per line");
  status->add_option("--interval-s", interval, "with --follow: seconds between lines");
  auto* tgt = app.add_subcommand("target", "set the target angle");
  tgt->add_option("DEG", target, "target theta2f in degrees")->required();
  auto* md = app.add_subcommand("mode", "request a mode");
  md->add_option("MODE", mode, "hold, maneuver, standby or safe")
      ->required()
      ->check(CLI::IsMember({"hold", "maneuver", "standby", "safe"}));
  auto* gn = app.add_subcommand("gains", "set the Eq. 15 gains");
  gn->add_option("--wn", wn, "natural frequency, rad/s")->required();
  gn->add_option("--zeta", zeta, "damping ratio")->required();
  // Subcommand options after the subcommand, global ones anywhere.
  for (auto* s : {status, tgt, md, gn}) s->fallthrough();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) {
      std::fprintf(out, "%s", app.help().c_str());
      return 0;
    }
    std::fprintf(err, "tether-cmd: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(err, "tether-cmd: %s\n", e.what());
    return 2;
  }
  double timeout_s = 0, interval_s = 0;
  if (!parse_finite_double(timeout, timeout_s) || timeout_s <= 0 || timeout_s > 3600) {
    std::fprintf(err, "tether-cmd: --timeout-s '%s': must be a number in (0, 3600]\n",
                 timeout.c_str());
    return 2;
  }
  if (!parse_finite_double(interval, interval_s) || interval_s < 0 || interval_s > 3600) {
    std::fprintf(err, "tether-cmd: --interval-s '%s': must be a number in [0, 3600]\n",
                 interval.c_str());
    return 2;
  }
  OperatorRequest req;
  if (tgt->parsed()) {
    double deg = 0;
    if (!parse_finite_double(target, deg) || deg <= -180.0 || deg > 180.0) {
      std::fprintf(err, "tether-cmd: target '%s': must be a number of degrees in (-180, 180]\n",
                   target.c_str());
      return 2;
    }
    req.set_target = true;
    req.target_rad = deg_to_rad(deg);
  }
  if (md->parsed() && !parse_mode_request(mode.c_str(), req.mode)) {
    std::fprintf(err, "tether-cmd: mode '%s': expected hold, maneuver, standby or safe\n",
                 mode.c_str());
    return 2;
  }
  if (gn->parsed()) {
    if (!parse_finite_double(wn, req.wn_rad_s) || !parse_finite_double(zeta, req.zeta) ||
        !check_gains(req.wn_rad_s, req.zeta) || req.wn_rad_s > 0.0065535 || req.zeta > 10.23) {
      std::fprintf(err,
                   "tether-cmd: gains --wn '%s' --zeta '%s': need finite wn in [1e-6, 6.55e-3] "
                   "rad/s and zeta in [0.05, 10.23]\n",
                   wn.c_str(), zeta.c_str());
      return 2;
    }
    req.set_gains = true;
  }

  can::OpenResult ob = can::open_bus(bus_spec);
  if (!ob.bus) {
    std::fprintf(err, "tether-cmd: %s\n", ob.error.c_str());
    return 1;
  }
  Cmd c{*ob.bus, {}};
  const auto timeout_ns = static_cast<int64_t>(timeout_s * 1e9);
  char line[512];

  if (status->parsed()) {
    if (!c.poll_status(timeout_ns)) {
      std::fprintf(err, "tether-cmd: no controller status on %s within %g s\n", bus_spec.c_str(),
                   timeout_s);
      return 1;
    }
    format_status(c.last, json, line, sizeof line);
    std::fprintf(out, "%s\n", line);
    std::fflush(out);
    if (!follow) return 0;
    const auto interval_ns = static_cast<int64_t>(interval_s * 1e9);
    while (!stop.load()) {
      const int64_t t0 = monotonic_now_ns();
      bool got = false;
      // Collect for one interval (the newest status wins), in slices so Ctrl-C is seen.
      while (!stop.load() && monotonic_now_ns() - t0 < interval_ns) {
        got = c.poll_status(std::min<int64_t>(100'000'000, interval_ns)) || got;
      }
      if (interval_ns == 0) got = c.poll_status(timeout_ns);
      if (stop.load()) break;
      if (!got && !c.poll_status(timeout_ns)) {
        std::fprintf(err, "tether-cmd: controller status lost on %s (nothing for %g s)\n",
                     bus_spec.c_str(), timeout_s);
        return 1;
      }
      format_status(c.last, json, line, sizeof line);
      std::fprintf(out, "%s\n", line);
      std::fflush(out);
    }
    return 0;
  }

  // Commands: the controller's node never sees our frames twice (a fresh E2E sender counter
  // per invocation is fine: the controller resets its operator E2E state between commands).
  FwNode node(*ob.bus, NodeConfig{}, monotonic_now_ns());
  const can::OperatorCommand cmd = to_command(req);
  const int64_t start = monotonic_now_ns();
  if (gn->parsed()) {
    for (int i = 0; i < 3; ++i) {
      node.send_operator(cmd);
      c.poll_status(200'000'000);
    }
    if (!c.have && !c.poll_status(timeout_ns)) {
      std::fprintf(err, "tether-cmd: gains sent, but no controller status on %s within %g s\n",
                   bus_spec.c_str(), timeout_s);
      return 1;
    }
    std::fprintf(out, "gains sent: wn=%g rad/s zeta=%g (not echoed in the status frames)\n",
                 req.wn_rad_s, req.zeta);
    return 0;
  }
  auto confirmed = [&]() {
    if (!c.have) return false;
    if (req.set_target && std::fabs(c.last.target_rad - req.target_rad) > 2e-6) return false;
    if (req.mode != ModeRequest::None &&
        static_cast<uint8_t>(c.last.mode) != static_cast<uint8_t>(req.mode)) {
      return false;
    }
    return true;
  };
  int64_t next_send = start;
  while (monotonic_now_ns() - start < timeout_ns && !stop.load()) {
    if (monotonic_now_ns() >= next_send) {
      node.send_operator(cmd);
      next_send = monotonic_now_ns() + 500'000'000;
    }
    c.have = false;
    c.poll_status(100'000'000);
    if (confirmed()) {
      format_status(c.last, false, line, sizeof line);
      std::fprintf(out, "confirmed: %s\n", line);
      return 0;
    }
  }
  if (!c.ever) {
    std::fprintf(err, "tether-cmd: no controller status on %s within %g s\n", bus_spec.c_str(),
                 timeout_s);
    return 1;
  }
  format_status(c.last, false, line, sizeof line);
  std::fprintf(err,
               "tether-cmd: not confirmed within %g s (rejected by the controller, or pending in "
               "boot/safe): %s\n",
               timeout_s, line);
  return 1;
}

}  // namespace tether::fw
