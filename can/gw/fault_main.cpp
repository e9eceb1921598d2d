// tether-fault: sends the plant's fault-injection frame (FaultInject, 0x210; kinds in
// plant/plant_node.hpp) on any bus, or prints it for tether-gw --at (deterministic injection).
//   tether-fault --bus unix:rig bias --value-deg 2        sensor bias step of +2 deg
//   tether-fault --bus unix:rig bias --clear              clear it
//   tether-fault --print res-stuck --value 500            frames for: tether-gw --at "T ab FRAME"
// E2E: FaultInject carries an alive counter checked by the plant. A one-shot tool cannot know
// the plant's last counter, so every command sends two frames: a primer with an unknown kind
// (255: counted by the plant as faults_rejected, no effect) and counter c, then the command
// with counter c+1. Whatever the plant's state, the primer is Initial/Repeated/WrongSequence/
// accepted-and-ignored, and the command is then OK (E2E resynchronises on WrongSequence).
#include <time.h>

#include <CLI/CLI.hpp>
#include "common/cli_number.hpp"
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <string>
#include <tuple>

#include "can/bus/bus.hpp"
#include "can/codec/messages.hpp"

namespace {
struct KindInfo {
  uint8_t wire;
  const char* unit;  // "rad", "ohm" or "" (no value)
  const char* what;
};
const std::map<std::string, KindInfo>& kinds() {
  static const std::map<std::string, KindInfo> k{
      {"all", {0, "", "clear every fault (with --clear)"}},
      {"stuck", {1, "rad", "sensor stuck at value"}},
      {"hold", {2, "", "sensor stuck at its last healthy reading"}},
      {"bias", {3, "rad", "sensor bias step of +value"}},
      {"noise", {4, "rad", "sensor noise burst, sigma value on theta"}},
      {"nan", {5, "", "sensor NaN (raw value outside the signal range)"}},
      {"range", {6, "rad", "sensor out of range: theta reads value (|value| > pi: invalid)"}},
      {"dropout", {7, "", "sensor dropout: no sensor frames"}},
      {"res-stuck", {8, "ohm", "resistor stuck at value"}},
      {"res-open", {9, "", "resistor stuck open circuit"}},
  };
  return k;
}
std::string frame_text(const ::can_frame& f) {
  char b[40];
  int n = std::snprintf(b, sizeof b, "%03X#", f.can_id & CAN_SFF_MASK);
  for (int i = 0; i < f.len; ++i) n += std::snprintf(b + n, sizeof b - static_cast<size_t>(n), "%02X", f.data[i]);
  return b;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace tether::can;
  CLI::App app{"tether-fault: plant fault injection (sensor and actuator faults) over CAN"};
  std::string bus_spec, kind;
  double value = NAN, value_deg = NAN;
  std::string value_text, value_deg_text;
  bool clear = false, print = false;
  int counter = -1;
  std::string kind_help = "fault kind:";
  for (const auto& [name, info] : kinds()) kind_help += std::string(" ") + name;
  app.add_option("kind", kind, kind_help)->required();
  app.add_option("--bus", bus_spec, "bus spec (vcan0, unix:NAME)");
  app.add_option("--value", value_text, "fault value (rad for sensor kinds, Ohm for res-stuck)");
  app.add_option("--value-deg", value_deg_text, "fault value in degrees (sensor kinds)");
  app.add_flag("--clear", clear, "clear this fault kind (all: every fault)");
  app.add_flag("--print", print, "print the frames (cansend syntax) instead of sending them");
  app.add_option("--counter", counter, "alive counter of the primer (default: from the clock)")->check(CLI::Range(0, 15));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::fprintf(stderr, "tether-fault: %s (see --help)\n", e.what());
    return 2;
  }
  // Values are parsed here, not by CLI11: decimal and finite only (no '', nan, inf, hex).
  for (const auto& [opt_name, text, out] : {std::tuple<const char*, const std::string*, double*>{"--value", &value_text, &value},
                                            {"--value-deg", &value_deg_text, &value_deg}}) {
    if (app.count(opt_name) == 0) continue;
    if (!tether::parse_finite_double(*text, *out)) {
      std::fprintf(stderr, "tether-fault: %s: '%s' is not a finite decimal number\n", opt_name, text->substr(0, 60).c_str());
      return 2;
    }
  }
  auto it = kinds().find(kind);
  if (it == kinds().end()) {
    std::fprintf(stderr, "tether-fault: unknown kind '%s' (%s)\n", kind.c_str(), kind_help.c_str());
    return 2;
  }
  const KindInfo info = it->second;
  if (!std::isnan(value_deg)) {
    if (!std::isnan(value)) {
      std::fprintf(stderr, "tether-fault: give --value or --value-deg, not both\n");
      return 2;
    }
    if (std::string(info.unit) != "rad") {
      std::fprintf(stderr, "tether-fault: --value-deg applies to sensor kinds only\n");
      return 2;
    }
    value = value_deg * std::numbers::pi / 180.0;
  }
  if (!clear) {
    if (info.wire == 0) {
      std::fprintf(stderr, "tether-fault: kind 'all' only clears (--clear)\n");
      return 2;
    }
    if (*info.unit != '\0' && !std::isfinite(value)) {
      std::fprintf(stderr, "tether-fault: kind '%s' needs a finite --value (%s)\n", kind.c_str(), info.unit);
      return 2;
    }
    if (*info.unit == '\0' && !std::isnan(value)) {
      std::fprintf(stderr, "tether-fault: kind '%s' takes no value\n", kind.c_str());
      return 2;
    }
  }
  if (!clear && kind == "res-stuck" && value < 0.0) {
    std::fprintf(stderr, "tether-fault: res-stuck --value %g: a resistance must be >= 0 ohm\n", value);
    return 2;
  }
  if (std::isnan(value)) value = 0;
  if (!print && bus_spec.empty()) {
    std::fprintf(stderr, "tether-fault: --bus SPEC is required (or --print)\n");
    return 2;
  }
  if (counter < 0) {
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);
    counter = static_cast<int>((ts.tv_nsec / 1000) % 16);
  }
  E2ESenderState tx{static_cast<uint8_t>(counter)};
  ::can_frame primer{}, cmd{};
  encode(FaultInject{false, 255, 0.0}, tx, primer);
  if (encode(FaultInject{!clear, info.wire, value}, tx, cmd) != EncodeStatus::Ok) {
    std::fprintf(stderr, "tether-fault: value %g cannot be encoded (float32 range)\n", value);
    return 2;
  }
  if (print) {
    std::printf("%s %s\n", frame_text(primer).c_str(), frame_text(cmd).c_str());
    return 0;
  }
  auto r = open_bus(bus_spec);
  if (!r.bus) {
    std::fprintf(stderr, "tether-fault: %s\n", r.error.c_str());
    return 1;
  }
  if (r.bus->send(primer) != BusStatus::Ok || r.bus->send(cmd) != BusStatus::Ok) {
    std::fprintf(stderr, "tether-fault: send failed: %s\n", std::string(r.bus->last_error()).c_str());
    return 1;
  }
  if (clear) {
    std::printf("tether-fault: cleared '%s' on %s\n", kind.c_str(), bus_spec.c_str());
  } else {
    std::printf("tether-fault: %s (%s%s%s) on %s; undo: tether-fault --bus %s %s --clear\n", info.what, kind.c_str(),
                *info.unit ? ", value " : "", *info.unit ? (std::to_string(value) + " " + info.unit).c_str() : "",
                bus_spec.c_str(), bus_spec.c_str(), kind.c_str());
  }
  return 0;
}
