// tether-fault: sends the plant's fault-injection frame (FaultInject, 0x210; kinds: can::kFaultKinds
// in can/codec/messages.hpp, what each does in plant/plant_node.hpp) on any bus, or prints it for
// tether-gw --at (deterministic injection).
//   tether-fault --bus unix:rig bias --value-deg 2        sensor bias step of +2 deg
//   tether-fault --bus unix:rig bias --clear              clear it
//   tether-fault --print res-stuck --value 500            frames for: tether-gw --at "T ab FRAME"
// E2E: FaultInject carries an alive counter checked by the plant. A one-shot tool cannot know
// the plant's last counter, so every command sends two frames: a primer with an unknown kind
// (255: counted by the plant as faults_rejected, no effect) and counter c, then the command
// with counter c+1. Whatever the plant's state, the primer is Initial/Repeated/WrongSequence/
// accepted-and-ignored, and the command is then OK (E2E resynchronises on WrongSequence).
//
// Output when sending (not with --print, which prints only "PRIMER COMMAND" in cansend syntax):
// a text line ("tether-fault: ... on BUS; undo: ..." or "tether-fault: cleared 'KIND' on BUS"),
// then one JSON line (common/json.hpp) saying what was injected:
//   {"injector":"tether-fault","kind":"bias","wire_kind":3,"value":0.0349,"unit":"rad",
//    "clear":false,"bus":"unix:rig","sim_time_s":1234.567}
//   kind       the kind's name as given (kFaultKinds), wire_kind its FaultInject::fault_kind
//   value      the value sent (rad or ohm, after --value-deg conversion); null for kinds without
//              one and with --clear
//   unit       "rad", "ohm" or "" (no value)
//   clear      true for --clear
//   sim_time_s the newest simulation time (SensorTime 0x112) seen on the bus before the frames
//              went out (can/gw/sim_clock.hpp); null when none was seen. --sim-sync-s S waits up
//              to S wall seconds for one first (0, the default: no wait, so usually null).
// --key-file PATH (mode 0600, can/codec/secoc.hpp): each frame is followed by its authenticator
// (0x211), which a plant with keys requires; without it a warning, and the frames go out as before.
// Errors: one line "tether-fault: error: ..."; exit 0 ok, 1 bus failure, 2 usage.
#include <time.h>

#include <CLI/CLI.hpp>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <string>
#include <string_view>

#include "can/bus/bus.hpp"
#include "can/codec/messages.hpp"
#include "can/codec/secoc.hpp"
#include "can/gw/sim_clock.hpp"
#include "common/cli_error.hpp"
#include "common/cli_number.hpp"
#include "common/json.hpp"

namespace {

using namespace tether::can;
namespace cli = tether::cli;

constexpr const char* kProgram = "tether-fault";

int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::string frame_text(const ::can_frame& f) {
  char b[40];
  int n = std::snprintf(b, sizeof b, "%03X#", f.can_id & CAN_SFF_MASK);
  for (int i = 0; i < f.len; ++i) n += std::snprintf(b + n, sizeof b - static_cast<size_t>(n), "%02X", f.data[i]);
  return b;
}

struct Options {
  std::string bus_spec, kind;
  double value = NAN, value_deg = NAN;
  bool clear = false, print = false;
  int counter = -1;
  double sim_sync_s = 0;
  std::string key_file;  // --key-file: sign both frames (can/codec/secoc.hpp)
  secoc::KeySet keys;
};

// Parses and checks the command line; -1 to go on, else the exit code (printed).
int parse(int argc, char** argv, Options& o, const FaultKindInfo*& info) {
  CLI::App app{"tether-fault: plant fault injection (sensor and actuator faults) over CAN", kProgram};
  std::string kind_help = "fault kind:";
  for (const FaultKindInfo& i : kFaultKinds) kind_help += std::string(" ") + i.name;
  app.add_option("kind", o.kind, kind_help)->required();
  app.add_option("--bus", o.bus_spec, "bus spec (vcan0, unix:NAME)");
  app.add_option("--value", o.value, "fault value (rad for sensor kinds, Ohm for res-stuck)")
      ->check(cli::FiniteDecimal());
  app.add_option("--value-deg", o.value_deg, "fault value in degrees (sensor kinds)")->check(cli::FiniteDecimal());
  app.add_flag("--clear", o.clear, "clear this fault kind (all: every fault)");
  app.add_flag("--print", o.print, "print the frames (cansend syntax) instead of sending them");
  app.add_option("--counter", o.counter, "alive counter of the primer (default: from the clock)")
      ->check(cli::DecimalUnsigned())
      ->check(CLI::Range(0, 15));
  app.add_option("--sim-sync-s", o.sim_sync_s,
                 "wait up to S wall seconds for a SensorTime (0x112) before sending, so that the JSON line "
                 "says at which simulation time the fault went out (0: no wait)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(0.0, 3600.0));
  app.add_option("--key-file", o.key_file, "SecOC keys (mode 0600): each frame is followed by its authenticator");
  if (const int rc = cli::parse_or_exit_code(app, argc, argv, kProgram); rc >= 0) return rc;
  if (std::string kerr; !o.key_file.empty() && !secoc::load_key_file(o.key_file, o.keys, kerr))
    return cli::usage_error(kProgram, "--key-file: " + kerr);
  if (o.print && o.keys.any())
    return cli::usage_error(kProgram, "--print with --key-file: an authenticator is only fresh when sent");

  info = fault_kind_named(o.kind);
  if (info == nullptr) return cli::usage_error(kProgram, "unknown kind '" + o.kind.substr(0, 60) + "' (" + kind_help + ")");
  if (!std::isnan(o.value_deg)) {
    if (!std::isnan(o.value)) return cli::usage_error(kProgram, "give --value or --value-deg, not both");
    if (std::string_view(info->unit) != "rad") return cli::usage_error(kProgram, "--value-deg applies to sensor kinds only");
    o.value = o.value_deg * std::numbers::pi / 180.0;
  }
  if (!o.clear) {
    if (info->kind == FaultKind::All) return cli::usage_error(kProgram, "kind 'all' only clears (--clear)");
    if (info->takes_value() && !std::isfinite(o.value))
      return cli::usage_error(kProgram, "kind '" + o.kind + "' needs a finite --value (" + info->unit + ")");
    if (!info->takes_value() && !std::isnan(o.value))
      return cli::usage_error(kProgram, "kind '" + o.kind + "' takes no value");
    if (info->kind == FaultKind::ActuatorStuckAt && o.value < 0.0)
      return cli::usage_error(kProgram, "res-stuck --value " + std::to_string(o.value) + ": a resistance must be >= 0 ohm");
  }
  if (std::isnan(o.value)) o.value = 0;
  if (!o.print && o.bus_spec.empty()) return cli::usage_error(kProgram, "--bus SPEC is required (or --print)");
  return -1;
}

// Waits up to sync_s wall seconds for a first valid SensorTime on the bus.
void sync_sim_time(Bus& bus, gw::SimClock& clock, double sync_s) {
  const int64_t end = clock_ns(CLOCK_MONOTONIC) + static_cast<int64_t>(sync_s * 1e9);
  while (!clock.sim_time_s()) {
    const int64_t left = end - clock_ns(CLOCK_MONOTONIC);
    if (left <= 0) return;
    RxFrame rx{};
    const BusStatus s = bus.receive(rx, left < 50'000'000 ? left : 50'000'000);
    if (s == BusStatus::Ok) clock.observe(rx.frame);
    else if (s != BusStatus::Timeout) return;
  }
}

// Everything already waiting on the bus, for the newest simulation time (bounded).
void drain_sim_time(Bus& bus, gw::SimClock& clock) {
  for (int i = 0; i < 4096; ++i) {
    RxFrame rx{};
    if (bus.receive(rx, 0) != BusStatus::Ok) return;
    clock.observe(rx.frame);
  }
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  const FaultKindInfo* info = nullptr;
  if (const int rc = parse(argc, argv, o, info); rc >= 0) return rc;
  if (o.counter < 0) o.counter = static_cast<int>((clock_ns(CLOCK_REALTIME) / 1000) % 16);
  E2ESenderState tx{static_cast<uint8_t>(o.counter)};
  const auto wire_kind = static_cast<uint8_t>(info->kind);
  ::can_frame primer{}, cmd{};
  encode(FaultInject{false, 255, 0.0}, tx, primer);
  if (encode(FaultInject{!o.clear, wire_kind, o.value}, tx, cmd) != EncodeStatus::Ok)
    return cli::usage_error(kProgram, "value " + std::to_string(o.value) + " cannot be encoded (float32 range)");
  if (o.print) {
    std::printf("%s %s\n", frame_text(primer).c_str(), frame_text(cmd).c_str());
    return cli::kExitOk;
  }
  auto r = open_bus(o.bus_spec);
  if (!r.bus) {
    cli::print_error(kProgram, r.error);
    return cli::kExitIo;
  }
  const ::can_filter st_flt{frame_spec(FrameId::SensorTime).can_id, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG};
  r.bus->set_filters(std::span<const ::can_filter>(&st_flt, 1));
  gw::SimClock clock;
  sync_sim_time(*r.bus, clock, o.sim_sync_s);
  drain_sim_time(*r.bus, clock);
  std::array<::can_frame, 4> out{primer, {}, cmd, {}};
  std::size_t n_out = 0;
  secoc::Signer signer(o.keys);
  if (!signer.enabled()) {
    std::fprintf(stderr, "%s: warning: no --key-file: the fault is sent unauthenticated\n", kProgram);
    out = {primer, cmd, {}, {}};
    n_out = 2;
  } else {
    const uint64_t fv = static_cast<uint64_t>(clock_ns(CLOCK_REALTIME) / 1000);
    if (!signer.sign(primer, fv, out[1]) || !signer.sign(cmd, fv, out[3])) {
      cli::print_error(kProgram, "--key-file: no FaultInject key in " + o.key_file);
      return cli::kExitUsage;
    }
    n_out = 4;
  }
  for (std::size_t i = 0; i < n_out; ++i) {
    if (r.bus->send(out[i]) != BusStatus::Ok) {
      cli::print_error(kProgram, "send failed: " + std::string(r.bus->last_error()));
      return cli::kExitIo;
    }
  }
  if (o.clear) {
    std::printf("tether-fault: cleared '%s' on %s\n", o.kind.c_str(), o.bus_spec.c_str());
  } else {
    std::printf("tether-fault: %s (%s%s%s) on %s; undo: tether-fault --bus %s %s --clear\n", info->what,
                o.kind.c_str(), info->takes_value() ? ", value " : "",
                info->takes_value() ? (std::to_string(o.value) + " " + info->unit).c_str() : "", o.bus_spec.c_str(),
                o.bus_spec.c_str(), o.kind.c_str());
  }
  tether::Json j;
  j["injector"] = "tether-fault";
  j["kind"] = info->name;
  j["wire_kind"] = wire_kind;
  j["value"] = info->takes_value() && !o.clear ? tether::Json(o.value) : tether::Json(nullptr);
  j["unit"] = info->unit;
  j["clear"] = o.clear;
  j["bus"] = o.bus_spec;
  j["sim_time_s"] = clock.sim_time_s() ? tether::Json(*clock.sim_time_s()) : tether::Json(nullptr);
  if (!tether::write_json_line(stdout, j)) {
    cli::print_error(kProgram, "writing standard output failed");
    return cli::kExitIo;
  }
  return cli::kExitOk;
}
