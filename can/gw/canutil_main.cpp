// tether-canutil: can-utils-like tools that work on every bus spec (vcan0, unix:NAME), for the
// fault scripts. can-utils cannot reach the unix bus; on vcan either works.
//   send   SPEC FRAME...            frames in cansend syntax (123#DEADBEEF)
//   dump   SPEC                     print frames (candump -L style); --log FILE writes candump -l
//   replay SPEC FILE                send the frames of a candump -l log (canplayer-like)
//   flood  SPEC --id ID             a babbling node: the same id as fast as allowed
//   spoof  SPEC --id ID             capture the next frame of ID, forge its E2E counter / data ID,
//                                   send it (spurious frame with a wrong counter or data ID);
//                                   with --follow --count N it follows each of the next N genuine
//                                   frames at once, forging the newest one received (counter+1
//                                   takeover: the genuine next one then looks like a repeat);
//                                   --setpoint-ohm V / --open-circuit (0x100) and --sim-time-s T
//                                   (0x112, the next sample's time) forge the payload as well;
//                                   --trigger TID sends each forgery when a frame of TID passes
//                                   (built from the newest frame of ID seen before it);
//                                   --burst N sends N forgeries per genuine frame, the j-th with
//                                   counter + delta + j-1 (and the sample j ahead): one of them
//                                   still fits when the forger lags the stream by a few frames
// Every command prints one summary line; SIGINT/SIGTERM stop it (summary still printed).
// Errors: one line "tether-canutil: error: ..."; exit 0 ok, 1 I/O or bus failure (send: a frame
// not sent; spoof: fewer frames forged than asked), 2 usage.
//
// Simulation time of an injection (replay, flood, spoof): these also receive the SensorTime
// frames (0x112) on the same bus and keep the newest valid simulation time (can/gw/sim_clock.hpp),
// draining what is waiting (non-blocking) before every frame they send. As soon as the first
// frame is on the bus they print
//   tether-canutil CMD: first frame sent at sim_t=10000.000 s     (sim_t=unknown: none seen yet)
// followed by one JSON line (common/json.hpp) saying what is being injected:
//   {"injector":"canutil-spoof","fault":"spoof-counter","bus":"unix:x","id":"0x110",
//    "first_frame_sim_time_s":10000.0,"sent":true,...}
//   injector                "canutil-spoof", "canutil-replay" or "canutil-flood"
//   fault                   spoof: "spoof-counter" (CRC over the frame's own data ID) or
//                           "spoof-data-id"; replay: "replay"; flood: "flood"
//   bus                     the bus spec
//   id                      the identifier injected ("0x110"; replay: the --id filter, or null)
//   first_frame_sim_time_s  the newest simulation time seen when the first frame went out, null
//                           when unknown
//   sent                    true (the line is printed at the first frame); a command that ends
//                           without sending any frame prints the line at its end with false
//   spoof also: counter_delta, data_id ("0xE110"), own_data_id (bool), count (asked for),
//               payload ("copy", "setpoint", "open_circuit" or "sim_time"), value (the forged
//               setpoint in Ohm or simulation time in s; null for copy and open_circuit),
//               follow (bool), skipped (follow: older captures not forged; in the summary line),
//               trigger ("0x120", or null), burst
//   replay also: file, loops, timed
//   flood also: rate_hz, len
// and their summary line ends in "; first frame at sim_t=10000.000 s" (or "; no frame sent").
// --sim-sync-s S waits up to S wall seconds for a first SensorTime before the first frame, so
// that a tool which has only just joined the bus can say when it acted (0, the default: no wait).
#include <signal.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "can/bus/bus.hpp"
#include "can/bus/candump_log.hpp"
#include "can/codec/catalogue.hpp"
#include "can/gw/sim_clock.hpp"
#include "can/gw/spoof.hpp"
#include "common/cli_error.hpp"
#include "common/clock.hpp"
#include "common/cli_number.hpp"
#include "common/json.hpp"

namespace {

using namespace tether::can;
namespace cli = tether::cli;
using tether::Json;

constexpr const char* kProgram = "tether-canutil";

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

void sleep_until(int64_t t_ns) {
  const timespec ts = tether::to_timespec(t_ns);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && !g_stop) {
  }
}

// "tether-canutil: error: CMD: MESSAGE"; returns code.
int fail(int code, const std::string& cmd, const std::string& message) {
  cli::print_error(kProgram, cmd + ": " + message);
  return code;
}

std::string hex(uint32_t v, int width = 0) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%0*X", width, v);
  return b;
}

std::string short_number(double v) {  // as printf's %g
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

bool parse_frame_text(const std::string& text, ::can_frame& f, std::string& err) {
  CandumpEntry e;
  if (!parse_candump_line("(0.000000) x " + text, e, err)) {
    err = "bad frame '" + text + "': " + err + " (expected cansend syntax, e.g. 123#DEADBEEF)";
    return false;
  }
  f = e.frame;
  return true;
}

// An identifier filter: ID or ID/MASK, hex.
struct IdFilter {
  uint32_t id = 0, mask = CAN_EFF_MASK;
  bool matches(const ::can_frame& f) const { return (f.can_id & CAN_EFF_MASK & mask) == (id & mask); }
};

bool parse_id(const std::string& s, IdFilter& out, std::string& err) {
  auto slash = s.find('/');
  auto num = [](const std::string& t, uint32_t& v) {
    if (t.empty() || t[0] == '-') return false;
    errno = 0;
    char* end = nullptr;
    unsigned long x = std::strtoul(t.c_str(), &end, 16);
    if (errno || *end || x > CAN_EFF_MASK) return false;
    v = static_cast<uint32_t>(x);
    return true;
  };
  out.mask = CAN_EFF_MASK;
  if (!num(s.substr(0, slash), out.id) || (slash != std::string::npos && !num(s.substr(slash + 1), out.mask))) {
    err = "bad identifier '" + s + "' (hex, e.g. 110 or 0x110, optionally /MASK)";
    return false;
  }
  return true;
}

// Opens the bus; prints the error (and returns null) when it cannot.
std::unique_ptr<Bus> open_or_report(const std::string& cmd, const std::string& spec) {
  auto r = open_bus(spec);
  if (!r.bus) fail(cli::kExitIo, cmd, r.error);
  return std::move(r.bus);
}

void install_signal_handlers() {
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

constexpr canid_t kSensorTimeId = frame_spec(FrameId::SensorTime).can_id;  // 0x112
constexpr canid_t kExactMatch = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;

// The simulation time of an injector's first frame, and the lines that report it (see the
// header comment).
struct InjectionClock {
  InjectionClock(const char* command, Json what) : cmd(command), injection(std::move(what)) {}
  const char* cmd;
  Json injection;  // injector, fault, bus, id, ...: completed and printed at the first frame
  gw::SimClock clock;
  bool sent_any = false;
  std::optional<double> first_sim_time_s;

  // Reads every frame waiting (non-blocking, bounded so that a babbling bus cannot stall the
  // caller), feeds each to the clock and hands it to on_frame.
  template <class F>
  void drain(Bus& bus, F&& on_frame) {
    for (int i = 0; i < 4096; ++i) {
      RxFrame rx{};
      if (bus.receive(rx, 0) != BusStatus::Ok) return;
      clock.observe(rx.frame);
      on_frame(rx.frame);
    }
  }
  void drain(Bus& bus) {
    drain(bus, [](const ::can_frame&) {});
  }
  // Waits up to sync_s wall seconds for the first valid SensorTime (returns at once if known).
  void sync(Bus& bus, double sync_s) {
    const int64_t end = tether::monotonic_ns() + static_cast<int64_t>(sync_s * 1e9);
    while (!g_stop && !clock.sim_time_s()) {
      const int64_t left = end - tether::monotonic_ns();
      if (left <= 0) return;
      RxFrame rx{};
      const BusStatus s = bus.receive(rx, left < 50'000'000 ? left : 50'000'000);
      if (s == BusStatus::Ok) clock.observe(rx.frame);
      else if (s != BusStatus::Timeout) return;
    }
  }
  void print_injection(bool sent) {
    injection["first_frame_sim_time_s"] = first_sim_time_s ? Json(*first_sim_time_s) : Json(nullptr);
    injection["sent"] = sent;
    tether::write_json_line(stdout, injection);
  }
  // Called after every send that put a frame on the bus.
  void sent() {
    if (sent_any) return;
    sent_any = true;
    first_sim_time_s = clock.sim_time_s();
    const std::string t = gw::format_sim_time(first_sim_time_s);
    std::printf("tether-canutil %s: first frame sent at sim_t=%s%s\n", cmd, t.c_str(), first_sim_time_s ? " s" : "");
    print_injection(true);
  }
  // The end of the summary line.
  std::string summary() const {
    if (!sent_any) return "; no frame sent";
    return "; first frame at sim_t=" + gw::format_sim_time(first_sim_time_s) + (first_sim_time_s ? " s" : "");
  }
  // After the summary line: the JSON line of a command that never sent a frame.
  void finish() {
    if (!sent_any) print_injection(false);
  }
};

const char* const kSyncHelp =
    "wait up to S wall seconds for a SensorTime (0x112) before the first frame, so that its simulation time is "
    "known (0: no wait)";

// ---- send --------------------------------------------------------------------------------------
struct SendCmd {
  std::string bus;
  std::vector<std::string> frames;
  int count = 1;
  double gap_ms = 0;
};

void add_send(CLI::App& app, SendCmd& c) {
  auto* s = app.add_subcommand("send", "send frames (cansend syntax)");
  s->add_option("bus", c.bus, "bus spec")->required();
  s->add_option("frames", c.frames, "frames, e.g. 123#DEADBEEF")->required();
  s->add_option("--count", c.count, "repeat the list N times")->check(CLI::Range(1, 100000000));
  s->add_option("--gap-ms", c.gap_ms, "pause between frames")->check(cli::FiniteDecimal())->check(CLI::Range(0.0, 3.6e6));
}

int run_send(const SendCmd& c) {
  std::vector<::can_frame> fs;
  std::string err;
  for (const auto& t : c.frames) {
    ::can_frame f{};
    if (!parse_frame_text(t, f, err)) return fail(cli::kExitUsage, "send", err);
    fs.push_back(f);
  }
  auto bus = open_or_report("send", c.bus);
  if (!bus) return cli::kExitIo;
  long sent = 0, failed = 0;
  int64_t next = tether::monotonic_ns();
  for (int k = 0; k < c.count && !g_stop; ++k) {
    for (const auto& f : fs) {
      if (g_stop) break;
      (bus->send(f) == BusStatus::Ok ? sent : failed)++;
      next += static_cast<int64_t>(c.gap_ms * 1e6);
      if (c.gap_ms > 0) sleep_until(next);
    }
  }
  std::printf("tether-canutil send: %s: %ld frames sent, %ld failed\n", c.bus.c_str(), sent, failed);
  return failed ? cli::kExitIo : cli::kExitOk;
}

// ---- dump --------------------------------------------------------------------------------------
struct DumpCmd {
  std::string bus, log_path, id_text;
  long max_frames = 0;
  double duration_s = 0;
  bool quiet = false;
};

void add_dump(CLI::App& app, DumpCmd& c) {
  auto* s = app.add_subcommand("dump", "print received frames");
  s->add_option("bus", c.bus, "bus spec")->required();
  s->add_option("--log", c.log_path, "also write a candump -l log");
  s->add_option("--count", c.max_frames, "stop after N frames (0: no limit)")->check(CLI::Range(0L, 1L << 40));
  s->add_option("--duration-s", c.duration_s, "stop after S wall seconds (0: no limit)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(0.0, 1e7));
  s->add_option("--id", c.id_text, "only this identifier (hex, ID or ID/MASK)");
  s->add_flag("--quiet", c.quiet, "print only the summary");
}

int run_dump(const DumpCmd& c) {
  IdFilter filter;
  std::string err;
  if (!c.id_text.empty() && !parse_id(c.id_text, filter, err)) return fail(cli::kExitUsage, "dump", err);
  auto bus = open_or_report("dump", c.bus);
  if (!bus) return cli::kExitIo;
  CandumpWriter w;
  if (!c.log_path.empty() && !w.open(c.log_path)) return fail(cli::kExitIo, "dump", w.error());
  const std::string chan = candump_channel_name(c.bus);
  const int64_t end = c.duration_s > 0 ? tether::monotonic_ns() + static_cast<int64_t>(c.duration_s * 1e9) : INT64_MAX;
  long n = 0;
  while (!g_stop && tether::monotonic_ns() < end && (c.max_frames == 0 || n < c.max_frames)) {
    RxFrame rx{};
    const BusStatus s = bus->receive(rx, 50'000'000);
    if (s == BusStatus::Timeout) continue;
    if (s != BusStatus::Ok) {
      fail(cli::kExitIo, "dump", "receive: " + std::string(bus->last_error()));
      break;
    }
    if (!c.id_text.empty() && !filter.matches(rx.frame)) continue;
    ++n;
    if (w.is_open()) w.write(rx, chan);
    if (!c.quiet) {
      std::printf("%s\n", format_candump_line(rx.timestamp_ns, chan, rx.frame).c_str());
      std::fflush(stdout);
    }
  }
  w.close();
  std::printf("tether-canutil dump: %s: %ld frames%s%s\n", c.bus.c_str(), n, c.log_path.empty() ? "" : " logged to ",
              c.log_path.c_str());
  return cli::kExitOk;
}

// ---- replay ------------------------------------------------------------------------------------
struct ReplayCmd {
  std::string bus, file, id_text;
  bool timed = false;
  double gap_ms = 0;
  int loops = 1;
  double sim_sync_s = 0;
};

void add_replay(CLI::App& app, ReplayCmd& c) {
  auto* s = app.add_subcommand("replay", "send the frames of a candump -l log");
  s->add_option("bus", c.bus, "bus spec")->required();
  s->add_option("file", c.file, "candump -l log")->required();
  s->add_option("--id", c.id_text, "only this identifier (hex, ID or ID/MASK)");
  s->add_flag("--timed", c.timed, "keep the log's time gaps (default: --gap-ms)");
  s->add_option("--gap-ms", c.gap_ms, "pause between frames when not --timed")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(0.0, 3.6e6));
  s->add_option("--loop", c.loops, "play the log N times")->check(CLI::Range(1, 1000000));
  s->add_option("--sim-sync-s", c.sim_sync_s, kSyncHelp)->check(cli::FiniteDecimal())->check(CLI::Range(0.0, 3600.0));
}

int run_replay(const ReplayCmd& c) {
  IdFilter filter;
  std::string err;
  if (!c.id_text.empty() && !parse_id(c.id_text, filter, err)) return fail(cli::kExitUsage, "replay", err);
  CandumpLog log = read_candump_log(c.file);
  if (!log.io_ok) return fail(cli::kExitIo, "replay", log.io_error);
  if (log.error_count > 0)
    return fail(cli::kExitUsage, "replay",
                c.file + " line " + std::to_string(log.errors.front().line) + ": " + log.errors.front().message + " (" +
                    std::to_string(log.error_count) + " bad lines)");
  auto bus = open_or_report("replay", c.bus);
  if (!bus) return cli::kExitIo;
  ::can_filter st_flt{kSensorTimeId, kExactMatch};
  bus->set_filters(std::span<const ::can_filter>(&st_flt, 1));
  Json what;
  what["injector"] = "canutil-replay";
  what["fault"] = "replay";
  what["bus"] = c.bus;
  what["id"] = c.id_text.empty() ? Json(nullptr) : Json(c.id_text);
  what["file"] = c.file;
  what["loops"] = c.loops;
  what["timed"] = c.timed;
  InjectionClock ic{"replay", std::move(what)};
  ic.sync(*bus, c.sim_sync_s);
  long sent = 0, failed = 0;
  for (int l = 0; l < c.loops && !g_stop; ++l) {
    const int64_t start = tether::monotonic_ns();
    const int64_t t0 = log.entries.empty() ? 0 : log.entries.front().timestamp_ns;
    int64_t next = start;
    for (const auto& e : log.entries) {
      if (g_stop) break;
      if (!c.id_text.empty() && !filter.matches(e.frame)) continue;
      if (c.timed) sleep_until(start + (e.timestamp_ns - t0));
      ic.drain(*bus);
      if (bus->send(e.frame) == BusStatus::Ok) {
        ++sent;
        ic.sent();
      } else {
        ++failed;
      }
      if (!c.timed && c.gap_ms > 0) sleep_until(next += static_cast<int64_t>(c.gap_ms * 1e6));
    }
  }
  std::printf("tether-canutil replay: %s: %ld frames of %s sent, %ld failed%s\n", c.bus.c_str(), sent, c.file.c_str(),
              failed, ic.summary().c_str());
  ic.finish();
  return cli::kExitOk;
}

// ---- flood -------------------------------------------------------------------------------------
struct FloodCmd {
  std::string bus, id_text;
  double rate_hz = 0, duration_s = 0;
  int len = 8;
  double sim_sync_s = 0;
};

void add_flood(CLI::App& app, FloodCmd& c) {
  auto* s = app.add_subcommand("flood", "babbling node: one identifier at a high rate");
  s->add_option("bus", c.bus, "bus spec")->required();
  s->add_option("--id", c.id_text, "identifier (hex); low ids win arbitration")->required();
  s->add_option("--rate-hz", c.rate_hz, "frames per second (0: as fast as possible)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(0.0, 1e7));
  s->add_option("--duration-s", c.duration_s, "stop after S wall seconds (0: until SIGINT)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(0.0, 1e7));
  s->add_option("--len", c.len, "payload length")->check(CLI::Range(0, 8));
  s->add_option("--sim-sync-s", c.sim_sync_s, kSyncHelp)->check(cli::FiniteDecimal())->check(CLI::Range(0.0, 3600.0));
}

int run_flood(const FloodCmd& c) {
  IdFilter id;
  std::string err;
  if (!parse_id(c.id_text, id, err)) return fail(cli::kExitUsage, "flood", err);
  auto bus = open_or_report("flood", c.bus);
  if (!bus) return cli::kExitIo;
  ::can_filter st_flt{kSensorTimeId, kExactMatch};
  bus->set_filters(std::span<const ::can_filter>(&st_flt, 1));
  Json what;
  what["injector"] = "canutil-flood";
  what["fault"] = "flood";
  what["bus"] = c.bus;
  what["id"] = hex(id.id);
  what["rate_hz"] = c.rate_hz;
  what["len"] = c.len;
  InjectionClock ic{"flood", std::move(what)};
  ic.sync(*bus, c.sim_sync_s);
  ::can_frame f{};
  f.can_id = id.id > CAN_SFF_MASK ? (id.id | CAN_EFF_FLAG) : id.id;
  f.len = static_cast<uint8_t>(c.len);
  const int64_t start = tether::monotonic_ns();
  const int64_t end = c.duration_s > 0 ? start + static_cast<int64_t>(c.duration_s * 1e9) : INT64_MAX;
  const int64_t period = c.rate_hz > 0 ? static_cast<int64_t>(1e9 / c.rate_hz) : 0;
  int64_t next = start;
  uint64_t sent = 0, full = 0, attempts = 0;
  while (!g_stop && tether::monotonic_ns() < end) {
    for (int i = 0; i < c.len; ++i) f.data[i] = static_cast<uint8_t>(sent >> (8 * (i % 4)));
    // The newest simulation time before the first frame; after it, every 64 frames only keeps
    // the receive queue short (the first frame's time is all that is reported), so that the
    // flood stays as fast as without receiving.
    if (!ic.sent_any || (attempts & 63) == 0) ic.drain(*bus);
    ++attempts;
    const BusStatus s = bus->send(f);
    if (s == BusStatus::Ok) {
      ++sent;
      ic.sent();
    } else {
      ++full;
    }
    if (period > 0) sleep_until(next += period);
    else if (s != BusStatus::Ok) sleep_until(tether::monotonic_ns() + 100'000);  // back off on a full queue
  }
  const double secs = static_cast<double>(tether::monotonic_ns() - start) / 1e9;
  std::printf("tether-canutil flood: %s: id 0x%X, %llu frames in %.2f s (%.0f/s), %llu not sent "
              "(queue full), %llu peer drops%s\n",
              c.bus.c_str(), id.id, static_cast<unsigned long long>(sent), secs, static_cast<double>(sent) / secs,
              static_cast<unsigned long long>(full), static_cast<unsigned long long>(bus->counters().tx_peer_dropped),
              ic.summary().c_str());
  ic.finish();
  return cli::kExitOk;
}

// ---- spoof -------------------------------------------------------------------------------------
struct SpoofCmd {
  std::string bus, id_text, data_id_text, trigger_text;
  int counter_delta = 8;
  int count = 1;
  double timeout_s = 5;
  double sim_sync_s = 0;
  std::optional<double> setpoint_ohm, sim_time_s;
  bool open_circuit = false;
  bool follow = false;
  int burst = 1;
};

void add_spoof(CLI::App& app, SpoofCmd& c) {
  auto* s = app.add_subcommand("spoof", "forge the next frame of an id with a wrong counter or data ID");
  s->add_option("bus", c.bus, "bus spec")->required();
  s->add_option("--id", c.id_text, "identifier of an E2E frame (hex)")->required();
  s->add_option("--counter-delta", c.counter_delta, "added to the alive counter (0: repeated)")->check(CLI::Range(0, 15));
  s->add_option("--data-id", c.data_id_text, "compute the CRC over this data ID (hex) instead of the frame's own");
  s->add_option("--count", c.count, "forged frames to send (one per captured frame)")->check(CLI::Range(1, 1000000));
  s->add_option("--timeout-s", c.timeout_s, "give up when no frame of the id comes")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(0.01, 3600.0));
  s->add_option("--sim-sync-s", c.sim_sync_s,
                "skip the frames of the id captured before a first SensorTime (0x112) was seen, for at most S "
                "wall seconds (within --timeout-s), so that the first forged frame's simulation time is known (0: no "
                "wait)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(0.0, 3600.0));
  auto* sp = s->add_option("--setpoint-ohm", c.setpoint_ohm, "0x100 only: the forged ResistorSetpoint commands this")
                 ->check(cli::FiniteDecimal())
                 ->check(CLI::Range(0.0, 100000.0));
  auto* oc = s->add_flag("--open-circuit", c.open_circuit, "0x100 only: the forged ResistorSetpoint commands an open circuit");
  auto* st = s->add_option("--sim-time-s", c.sim_time_s, "0x112 only: the forged SensorTime says this simulation time")
                 ->check(cli::FiniteDecimal())
                 ->check(CLI::Range(0.0, 6.87e7));
  s->add_flag("--follow", c.follow,
              "forge only the newest captured frame, right after it (older captures are skipped): each forgery "
              "follows the genuine frame the receivers saw last");
  s->add_option("--trigger", c.trigger_text,
                "send each forgery when a frame of this identifier (hex) passes, built from the newest frame of --id "
                "seen before it (e.g. --id 112 --trigger 120: a sample's time forged as the step that makes it is "
                "on the bus, ahead of the genuine one)");
  s->add_option("--burst", c.burst,
                 "forgeries per captured frame: the j-th (1..N) with alive counter + delta + j-1 and, with --sim-time-s, "
                 "for the sample j ahead")
      ->check(CLI::Range(1, 12));
  sp->excludes(oc);
  sp->excludes(st);
  oc->excludes(st);
}

int run_spoof(const SpoofCmd& c) {
  IdFilter idf;
  std::string err;
  if (!parse_id(c.id_text, idf, err)) return fail(cli::kExitUsage, "spoof", err);
  const uint32_t id = idf.id;
  uint16_t own_id = 0;
  if (!gw::catalogue_data_id(id, own_id))
    return fail(cli::kExitUsage, "spoof", hex(id) + " is not an E2E-protected catalogue frame");
  constexpr uint32_t kSetpointId = frame_spec(FrameId::ResistorSetpoint).can_id;
  if ((c.setpoint_ohm || c.open_circuit) && id != kSetpointId)
    return fail(cli::kExitUsage, "spoof", "--setpoint-ohm/--open-circuit need --id " + hex(kSetpointId));
  if (c.sim_time_s && id != kSensorTimeId)
    return fail(cli::kExitUsage, "spoof", "--sim-time-s needs --id " + hex(kSensorTimeId));
  const char* payload = c.open_circuit ? "open_circuit" : c.setpoint_ohm ? "setpoint" : c.sim_time_s ? "sim_time" : "copy";
  uint16_t data_id = own_id;
  if (!c.data_id_text.empty()) {
    IdFilter d;
    if (!parse_id(c.data_id_text, d, err) || d.id > 0xFFFF)
      return fail(cli::kExitUsage, "spoof", "bad --data-id '" + c.data_id_text + "' (hex, 16 bits)");
    data_id = static_cast<uint16_t>(d.id);
  }
  IdFilter trig;
  if (!c.trigger_text.empty() && (!parse_id(c.trigger_text, trig, err) || trig.mask != CAN_EFF_MASK))
    return fail(cli::kExitUsage, "spoof", "bad --trigger '" + c.trigger_text + "' (one hex identifier)");
  const bool triggered = !c.trigger_text.empty();
  auto bus = open_or_report("spoof", c.bus);
  if (!bus) return cli::kExitIo;
  // The frames of the id to forge, SensorTime for the simulation time of the injection, and the
  // trigger's frames.
  const ::can_filter flt[3] = {{id, kExactMatch}, {kSensorTimeId, kExactMatch}, {trig.id, kExactMatch}};
  bus->set_filters(std::span<const ::can_filter>(flt, triggered ? 3 : 2));
  Json what;
  what["injector"] = "canutil-spoof";
  what["fault"] = data_id == own_id ? "spoof-counter" : "spoof-data-id";
  what["bus"] = c.bus;
  what["id"] = hex(id);
  what["counter_delta"] = c.counter_delta;
  what["data_id"] = hex(data_id, 4);
  what["own_data_id"] = data_id == own_id;
  what["count"] = c.count;
  what["payload"] = payload;
  what["follow"] = c.follow;
  what["burst"] = c.burst;
  what["trigger"] = triggered ? Json(hex(trig.id)) : Json(nullptr);
  what["value"] = c.setpoint_ohm ? Json(*c.setpoint_ohm) : c.sim_time_s ? Json(*c.sim_time_s) : Json(nullptr);
  InjectionClock ic{"spoof", std::move(what)};
  std::deque<::can_frame> captured;  // frames of the id received, not yet forged
  std::optional<::can_frame> latest;  // --trigger: the newest frame of the id, not yet used
  auto route = [&](const ::can_frame& f) {
    if (triggered && filter_matches(flt[2], f.can_id)) {
      if (latest) captured.push_back(*latest);  // the trigger passed: forge from the newest
      latest.reset();
    }
    if (!filter_matches(flt[0], f.can_id)) return;
    if (triggered) {
      latest = f;
      return;
    }
    if (captured.size() >= 1024) captured.pop_front();
    captured.push_back(f);
  };
  int forged = 0;
  std::size_t skipped = 0;
  const int64_t t_open = tether::monotonic_ns();
  const int64_t deadline = t_open + static_cast<int64_t>(c.timeout_s * 1e9);
  const int64_t sync_end = t_open + static_cast<int64_t>(c.sim_sync_s * 1e9);
  while (!g_stop && forged < c.count && tether::monotonic_ns() < deadline) {
    if (captured.empty()) {
      RxFrame rx{};
      if (bus->receive(rx, 50'000'000) != BusStatus::Ok) continue;
      ic.clock.observe(rx.frame);
      route(rx.frame);
      continue;
    }
    ic.drain(*bus, route);  // the newest simulation time before the frame goes out
    if (!ic.clock.sim_time_s() && tether::monotonic_ns() < sync_end) {
      captured.clear();  // --sim-sync-s: not yet synchronised, wait for the next frame of the id
      continue;
    }
    if (c.follow && captured.size() > 1) {  // only the newest is the one the receivers saw last
      skipped += captured.size() - 1;
      captured.erase(captured.begin(), captured.end() - 1);
    }
    ::can_frame f = captured.front();
    captured.pop_front();
    if ((c.setpoint_ohm || c.open_circuit) && !gw::forge_setpoint(f, c.open_circuit, c.setpoint_ohm.value_or(0.0)))
      continue;  // a frame that does not decode (corrupted on the way): not a template
    bool any = false;
    for (int j = 1; j <= c.burst; ++j) {
      ::can_frame g = f;
      if (c.sim_time_s && !gw::forge_sensor_time(g, *c.sim_time_s, j)) break;
      gw::rewrite_e2e(g, c.counter_delta + j - 1, data_id);
      if (bus->send(g) == BusStatus::Ok) {
        any = true;
        ic.sent();
      }
    }
    if (any) ++forged;
  }
  std::printf("tether-canutil spoof: %s: %d forged frame(s) of 0x%X (counter %+d, CRC over data ID 0x%04X%s)%s%s\n",
              c.bus.c_str(), forged, id, c.counter_delta, data_id, data_id == own_id ? ", the frame's own" : ", wrong",
              c.follow ? ("; " + std::to_string(skipped) + " older capture(s) skipped").c_str() : "",
              ic.summary().c_str());
  ic.finish();
  if (forged != c.count)
    return fail(cli::kExitIo, "spoof",
                "only " + std::to_string(forged) + " of " + std::to_string(c.count) + " frame(s) forged (no frame of " +
                    hex(id) + " within " + short_number(c.timeout_s) + " s)");
  return cli::kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tether-canutil: send/dump/replay/flood/spoof on any bus (vcan0, unix:NAME)", kProgram};
  app.require_subcommand(1);
  SendCmd send;
  DumpCmd dump;
  ReplayCmd replay;
  FloodCmd flood;
  SpoofCmd spoof;
  add_send(app, send);
  add_dump(app, dump);
  add_replay(app, replay);
  add_flood(app, flood);
  add_spoof(app, spoof);
  if (const int rc = cli::parse_or_exit_code(app, argc, argv, kProgram); rc >= 0) return rc;
  install_signal_handlers();
  if (app.got_subcommand("send")) return run_send(send);
  if (app.got_subcommand("dump")) return run_dump(dump);
  if (app.got_subcommand("replay")) return run_replay(replay);
  if (app.got_subcommand("flood")) return run_flood(flood);
  if (app.got_subcommand("spoof")) return run_spoof(spoof);
  return cli::kExitUsage;
}
