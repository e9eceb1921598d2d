#include "firmware/cmd_app.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <spdlog/fmt/fmt.h>
#include <string>
#include <variant>

#include "can/bus/bus.hpp"
#include "can/bus/pump.hpp"
#include "common/cli_error.hpp"
#include "common/cli_number.hpp"
#include "common/physics.hpp"
#include "firmware/fw_node.hpp"
#include "firmware/rate_loop.hpp"
#include "firmware/wire_map.hpp"

namespace tether::fw {

namespace {
constexpr const char* kProgram = "tether-cmd";
constexpr uint32_t id_of(can::FrameId f) { return can::frame_spec(f).can_id; }

bool is_status_frame(uint32_t id) {
  return id == id_of(can::FrameId::HeartbeatController) ||
         id == id_of(can::FrameId::ControllerStatus) ||
         id == id_of(can::FrameId::ControllerResistance) || id == id_of(can::FrameId::ControllerLoop) ||
         id == id_of(can::FrameId::ControllerEstimate);
}

std::string fault_names(uint16_t flags) {
  std::string s;
  for (int b = 0; b < kFaultBitCount; ++b) {
    if ((flags & (1u << b)) == 0) continue;
    if (!s.empty()) s += ',';
    s += fault_bit_name(b);
  }
  return s;
}

const char* printed(const char* name) { return name != nullptr ? name : "unknown"; }
const char* law_name(uint8_t law) { return law == 1 ? "mintime" : law == 0 ? "eq13" : "unknown"; }
const char* estimator_name(const StatusView& s) {
  return s.estimate_seen ? printed(can::to_string(s.estimate.state)) : "none";
}
}  // namespace

bool StatusListener::handle(const ::can_frame& f, StatusView& out) {
  if ((f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0 || !is_status_frame(f.can_id)) {
    return false;
  }
  can::AnyMessage msg;
  if (!can::accepted(rx_.receive(f, msg))) {
    ++rejected_;
    return false;
  }
  bool complete = false, estimate_after_status = false;
  std::visit(
      [&](const auto& m) {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, can::Heartbeat>) {
          hb_.heartbeat_seen = true;
          hb_.uptime_s = m.uptime_s;
          hb_.state = m.state;
        } else if constexpr (std::is_same_v<M, can::ControllerEstimate>) {
          hb_.estimate_seen = true;
          hb_.estimate = m;
          if (have_last_) {
            last_.estimate_seen = true;
            last_.estimate = m;
            last_.heartbeat_seen = hb_.heartbeat_seen;
            last_.uptime_s = hb_.uptime_s;
            last_.state = hb_.state;
            out = last_;
            estimate_after_status = true;
          }
        } else if constexpr (std::is_same_v<M, can::ControllerStatus> ||
                             std::is_same_v<M, can::ControllerResistance> ||
                             std::is_same_v<M, can::ControllerLoop>) {
          complete = join_.add(m);
        }
      },
      msg);
  if (estimate_after_status) return true;
  if (!complete) return false;
  const can::ControllerReport& r = join_.sample();
  out = hb_;
  out.mode = mode_from_wire(r.mode).value_or(Mode::Boot);
  out.target_rad = r.target_rad;
  out.saturation = saturation_from_wire(r.saturation);
  out.fault_flags = r.fault_flags;
  out.cycle = r.cycle_counter;
  out.res_u_cmd_ohm = r.res_u_cmd_ohm;
  out.res_u_unclamped_ohm = r.res_u_unclamped_ohm;
  out.cycle_slips = r.cycle_slips;
  out.worst_exec_us = r.worst_exec_us;
  out.law = r.law;
  last_ = out;
  have_last_ = true;
  return true;
}

std::string format_status_text(const StatusView& s) {
  const std::string faults = fault_names(s.fault_flags);
  return fmt::format(
      "mode={} target_deg={:.4f} res_u_cmd_ohm={:.2f} res_u_unclamped_ohm={:.0f} saturation={} "
      "faults={} slips={} worst_exec_us={} uptime_s={} law={} estimator={} theta_hat_deg={:.4f} "
      "sigma_theta_deg={:.4f} bias_hat_deg={:.3f} res_i_hat_ohm={:.1f}",
      printed(can::to_string(to_wire(s.mode))), rad_to_deg(s.target_rad), s.res_u_cmd_ohm,
      s.res_u_unclamped_ohm, printed(can::to_string(to_wire(s.saturation))),
      faults.empty() ? "none" : faults, s.cycle_slips, s.worst_exec_us, s.uptime_s, law_name(s.law),
      estimator_name(s), rad_to_deg(s.estimate.theta_hat_rad), rad_to_deg(s.estimate.sigma_theta_rad),
      rad_to_deg(s.estimate.bias_hat_rad), s.estimate.res_i_hat_ohm);
}

Json status_json(const StatusView& s) {
  Json j;
  j["mode"] = printed(can::to_string(to_wire(s.mode)));
  j["target_deg"] = rad_to_deg(s.target_rad);
  j["res_u_cmd_ohm"] = s.res_u_cmd_ohm;
  j["res_u_unclamped_ohm"] = s.res_u_unclamped_ohm;
  j["saturation"] = printed(can::to_string(to_wire(s.saturation)));
  j["law"] = law_name(s.law);
  j["fault_flags"] = s.fault_flags;
  j["faults"] = fault_names(s.fault_flags);
  j["cycle_slips"] = s.cycle_slips;
  j["worst_exec_us"] = s.worst_exec_us;
  j["uptime_s"] = s.uptime_s;
  j["heartbeat_seen"] = s.heartbeat_seen;
  j["estimator_state"] = estimator_name(s);
  j["theta_hat_deg"] = rad_to_deg(s.estimate.theta_hat_rad);
  j["sigma_theta_deg"] = rad_to_deg(s.estimate.sigma_theta_rad);
  j["bias_hat_deg"] = rad_to_deg(s.estimate.bias_hat_rad);
  j["res_i_hat_ohm"] = s.estimate.res_i_hat_ohm;
  return j;
}

namespace {

struct Cmd {
  can::BusPump pump;
  StatusListener listener{};
  can::Sender tx{};
  can::secoc::Signer signer{can::secoc::KeySet{}};  // --key-file: each command is followed by its authenticator
  int64_t freshness_offset_ns = 0;
  StatusView last{};
  bool have = false;
  bool ever = false;

  // Receives for up to wait_ns; true when a new complete status arrived (then the frames
  // already pending are taken too, so the newest status wins).
  bool poll_status(int64_t wait_ns) {
    const int64_t end = monotonic_now_ns() + wait_ns;
    bool got = false;
    for (;;) {
      const int64_t now = monotonic_now_ns();
      if (!got && now >= end && wait_ns > 0) return false;
      const int64_t left = got ? 0 : std::max<int64_t>(0, end - now);
      int frames = 0;
      const can::BusStatus s = pump.receive(left, [&](const can::RxFrame& rx) {
        ++frames;
        StatusView v;
        if (listener.handle(rx.frame, v)) {
          last = v;
          have = true;
          ever = true;
          got = true;
        }
      });
      if (s == can::BusStatus::Ok) continue;  // burst limit: more pending
      if (s != can::BusStatus::Timeout || frames == 0 || got) return got;
    }
  }

  template <class M> bool send(const M& c) {
    ::can_frame f{};
    if (tx.encode(c, f) == can::EncodeStatus::NotANumber) return false;
    std::array<::can_frame, 2> frames{f, {}};
    std::size_t n = 1;
    if (signer.enabled() &&
        signer.sign(f, can::secoc::freshness_clock_us(monotonic_now_ns(), freshness_offset_ns), frames[1])) {
      n = 2;
    }
    return pump.send(std::span<const ::can_frame>(frames.data(), n), 0) == 0;
  }
};

int fail(std::FILE* err, int code, const std::string& msg) {
  std::fprintf(err, "%s: error: %s\n", kProgram, cli::one_line(msg).c_str());
  std::fflush(err);
  return code;
}

void print_line(std::FILE* out, const std::string& s) {
  std::fprintf(out, "%s\n", s.c_str());
  std::fflush(out);
}

}  // namespace

int run_cmd(int argc, const char* const* argv, const std::atomic<bool>& stop, std::FILE* out,
            std::FILE* err) {
  CLI::App app{"tether-cmd: operator tool for tether-fw", kProgram};
  std::string bus_spec = "vcan0", mode, key_file, law_arg;
  double law_target_deg = 0.0;
  double timeout_s = 3.0, interval_s = 1.0, target_deg = 0.0;
  OperatorRequest req;
  bool follow = false, json = false;
  app.add_option("--bus", bus_spec, "bus: vcan0/can0, unix:NAME or mem:NAME")->capture_default_str();
  app.add_option("--timeout-s", timeout_s, "wall seconds to wait for the controller, (0, 3600]")
      ->check(cli::FiniteDecimal());
  app.add_option("--key-file", key_file, "SecOC keys (mode 0600): sign the operator commands");
  app.require_subcommand(1);
  auto* status = app.add_subcommand("status", "print the controller status");
  status->add_flag("--follow", follow, "keep printing (Ctrl-C ends)");
  status->add_flag("--json", json, "one JSON object per line");
  status->add_option("--interval-s", interval_s, "with --follow: seconds between lines, [0, 3600]")
      ->check(cli::FiniteDecimal());
  auto* tgt = app.add_subcommand("target", "set the target angle");
  tgt->add_option("DEG", target_deg, "target theta2f in degrees, (-180, 180]")
      ->required()
      ->check(cli::FiniteDecimal());
  auto* md = app.add_subcommand("mode", "request a mode");
  md->add_option("MODE", mode, "hold, maneuver, standby or safe")
      ->required()
      ->check(CLI::IsMember({"hold", "maneuver", "standby", "safe"}));
  auto* gn = app.add_subcommand("gains", "set the Eq. 15 gains");
  gn->add_option("--wn", req.wn_rad_s, "natural frequency, rad/s")->required()->check(cli::FiniteDecimal());
  gn->add_option("--zeta", req.zeta, "damping ratio")->required()->check(cli::FiniteDecimal());
  auto* lw = app.add_subcommand("law", "choose the law of the next maneuvers");
  lw->add_option("LAW", law_arg, "eq13 (the paper's Eq. 13) or mintime (the minimum-time plan)")
      ->required()
      ->check(CLI::IsMember({"eq13", "mintime"}));
  auto* lw_target = lw->add_option("--target", law_target_deg,
                                   "with the law, a new target theta2f in degrees, (-180, 180]: accepted "
                                   "during a maneuver too")
                        ->check(cli::FiniteDecimal());
  // Subcommand options after the subcommand, global ones anywhere.
  for (auto* s : {status, tgt, md, gn, lw}) s->fallthrough();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) {
      std::fprintf(out, "%s", app.help().c_str());
      return cli::kExitOk;
    }
    return fail(err, cli::kExitUsage, std::string(e.what()) + " (see tether-cmd --help)");
  } catch (const std::exception& e) {
    return fail(err, cli::kExitUsage, e.what());
  }
  if (!(timeout_s > 0 && timeout_s <= 3600)) {
    return fail(err, cli::kExitUsage, fmt::format("--timeout-s {}: must be in (0, 3600]", timeout_s));
  }
  if (!(interval_s >= 0 && interval_s <= 3600)) {
    return fail(err, cli::kExitUsage, fmt::format("--interval-s {}: must be in [0, 3600]", interval_s));
  }
  if (tgt->parsed()) {
    if (!(target_deg > -180.0 && target_deg <= 180.0)) {
      return fail(err, cli::kExitUsage,
                  fmt::format("target {}: must be a number of degrees in (-180, 180]", target_deg));
    }
    req.set_target = true;
    req.target_rad = deg_to_rad(target_deg);
  }
  if (lw->parsed()) {
    if (!parse_law(law_arg.c_str(), req.law)) {
      return fail(err, cli::kExitUsage, "law '" + law_arg + "': expected eq13 or mintime");
    }
    req.set_law = true;
    if (lw_target->count() > 0) {
      if (!(law_target_deg > -180.0 && law_target_deg <= 180.0)) {
        return fail(err, cli::kExitUsage,
                    fmt::format("law --target {}: must be a number of degrees in (-180, 180]", law_target_deg));
      }
      req.set_target = true;
      req.target_rad = deg_to_rad(law_target_deg);
    }
  }
  if (md->parsed() && !parse_mode_request(mode.c_str(), req.mode)) {
    return fail(err, cli::kExitUsage, "mode '" + mode + "': expected hold, maneuver, standby or safe");
  }
  if (gn->parsed()) {
    if (!check_gains(req.wn_rad_s, req.zeta) || req.wn_rad_s > 0.0065535 || req.zeta > 10.23) {
      return fail(err, cli::kExitUsage,
                  fmt::format("gains --wn {} --zeta {}: need wn in [1e-6, 6.55e-3] rad/s and zeta in "
                              "[0.05, 10.23]",
                              req.wn_rad_s, req.zeta));
    }
    req.set_gains = true;
  }

  can::secoc::KeySet keys;
  if (std::string kerr; !key_file.empty() && !can::secoc::load_key_file(key_file, keys, kerr)) {
    return fail(err, cli::kExitUsage, "--key-file: " + kerr);
  }

  can::OpenResult ob = can::open_bus(bus_spec);
  if (!ob.bus) return fail(err, cli::kExitIo, ob.error);
  Cmd c{can::BusPump(*ob.bus)};
  c.signer = can::secoc::Signer(keys);
  c.freshness_offset_ns = can::secoc::wall_minus_monotonic_ns();
  if (!status->parsed() && !keys.any()) {
    std::fprintf(err, "%s: warning: no --key-file: the command is sent unauthenticated\n", kProgram);
    std::fflush(err);
  }
  const auto timeout_ns = static_cast<int64_t>(timeout_s * 1e9);

  if (status->parsed()) {
    auto print_status = [&] {
      print_line(out, json ? json_line(status_json(c.last)) : format_status_text(c.last));
    };
    if (!c.poll_status(timeout_ns)) {
      return fail(err, cli::kExitIo,
                  fmt::format("no controller status on {} within {} s", bus_spec, timeout_s));
    }
    print_status();
    if (!follow) return cli::kExitOk;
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
        return fail(err, cli::kExitIo,
                    fmt::format("controller status lost on {} (nothing for {} s)", bus_spec, timeout_s));
      }
      print_status();
    }
    return cli::kExitOk;
  }

  // Commands: a fresh E2E sender counter per invocation is fine: the controller resets its
  // operator E2E state between commands (firmware/fw_node.hpp).
  const can::OperatorCommand cmd = to_command(req);
  const int64_t start = monotonic_now_ns();
  if (gn->parsed()) {
    for (int i = 0; i < 3; ++i) {
      c.send(cmd);
      c.poll_status(200'000'000);
    }
    if (!c.have && !c.poll_status(timeout_ns)) {
      return fail(err, cli::kExitIo,
                  fmt::format("gains sent, but no controller status on {} within {} s", bus_spec,
                              timeout_s));
    }
    print_line(out, fmt::format("gains sent: wn={} rad/s zeta={} (not echoed in the status frames)",
                                req.wn_rad_s, req.zeta));
    return cli::kExitOk;
  }
  auto confirmed = [&]() {
    if (!c.have) return false;
    if (req.set_target && std::fabs(c.last.target_rad - req.target_rad) > 2e-6) return false;
    if (req.mode != ModeRequest::None && to_wire(c.last.mode) != to_wire(req.mode)) return false;
    if (req.set_law && c.last.law != static_cast<uint8_t>(to_wire(req.law))) return false;
    return true;
  };
  int64_t next_send = start;
  while (monotonic_now_ns() - start < timeout_ns && !stop.load()) {
    if (monotonic_now_ns() >= next_send) {
      if (lw->parsed()) {
        c.send(to_law_command(req.law, req.set_target, req.target_rad));
      } else {
        c.send(cmd);
      }
      next_send = monotonic_now_ns() + 500'000'000;
    }
    c.have = false;
    c.poll_status(100'000'000);
    if (confirmed()) {
      print_line(out, "confirmed: " + format_status_text(c.last));
      return cli::kExitOk;
    }
  }
  if (!c.ever) {
    return fail(err, cli::kExitIo,
                fmt::format("no controller status on {} within {} s", bus_spec, timeout_s));
  }
  return fail(err, cli::kExitIo,
              fmt::format("not confirmed within {} s (rejected by the controller{}, or pending in "
                          "boot/safe): {}",
                          timeout_s,
                          lw->parsed() && !req.set_target && c.last.mode == Mode::Maneuver
                              ? ": a law change alone is refused during a maneuver (give --target, or wait for hold)"
                              : "",
                          format_status_text(c.last)));
}

}  // namespace tether::fw
