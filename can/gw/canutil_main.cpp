// tether-canutil: can-utils-like tools that work on every bus spec (vcan0, unix:NAME), for the
// fault scripts. can-utils cannot reach the unix bus; on vcan either works.
//   send   SPEC FRAME...            frames in cansend syntax (123#DEADBEEF)
//   dump   SPEC                     print frames (candump -L style); --log FILE writes candump -l
//   replay SPEC FILE                send the frames of a candump -l log (canplayer-like)
//   flood  SPEC --id ID             a babbling node: the same id as fast as allowed
//   spoof  SPEC --id ID             capture the next frame of ID, forge its E2E counter / data ID,
//                                   send it (spurious frame with a wrong counter or data ID)
// Every command prints one summary line; SIGINT/SIGTERM stop it (summary still printed).
//
// Simulation time of an injection (replay, flood, spoof): these also receive the SensorTime
// frames (0x112) on the same bus and keep the newest valid simulation time (can/gw/sim_clock.hpp),
// draining what is waiting (non-blocking) before every frame they send. As soon as the first
// frame is on the bus they print
//   tether-canutil CMD: first frame sent at sim_t=10000.000 s     (sim_t=unknown: none seen yet)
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
#include <optional>
#include <string>
#include <vector>

#include "can/bus/bus.hpp"
#include "can/bus/candump_log.hpp"
#include "can/codec/catalogue.hpp"
#include "can/gw/sim_clock.hpp"
#include "can/gw/spoof.hpp"
#include "common/cli_number.hpp"

namespace {

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
void sleep_until(int64_t t_ns) {
  timespec ts{static_cast<time_t>(t_ns / 1'000'000'000), static_cast<long>(t_ns % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && !g_stop) {
  }
}

bool parse_frame_text(const std::string& text, ::can_frame& f, std::string& err) {
  tether::can::CandumpEntry e;
  if (!tether::can::parse_candump_line("(0.000000) x " + text, e, err)) {
    err = "bad frame '" + text + "': " + err + " (expected cansend syntax, e.g. 123#DEADBEEF)";
    return false;
  }
  f = e.frame;
  return true;
}

bool parse_id(const std::string& s, uint32_t& id, uint32_t& mask, std::string& err) {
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
  mask = CAN_EFF_MASK;
  if (!num(s.substr(0, slash), id) || (slash != std::string::npos && !num(s.substr(slash + 1), mask))) {
    err = "bad identifier '" + s + "' (hex, e.g. 110 or 0x110, optionally /MASK)";
    return false;
  }
  return true;
}

std::unique_ptr<tether::can::Bus> open_or_die(const std::string& spec) {
  auto r = tether::can::open_bus(spec);
  if (!r.bus) std::fprintf(stderr, "tether-canutil: %s\n", r.error.c_str());
  return std::move(r.bus);
}

constexpr canid_t kSensorTimeId = tether::can::frame_spec(tether::can::FrameId::SensorTime).can_id;  // 0x112
constexpr canid_t kExactMatch = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;

// The simulation time of an injector's first frame (see the header comment).
struct InjectionClock {
  explicit InjectionClock(const char* command) : cmd(command) {}
  const char* cmd;
  tether::can::gw::SimClock clock;
  bool sent_any = false;
  std::optional<double> first_sim_time_s;

  // Reads every frame waiting (non-blocking, bounded so that a babbling bus cannot stall the
  // caller), feeds each to the clock and hands it to on_frame.
  template <class F>
  void drain(tether::can::Bus& bus, F&& on_frame) {
    for (int i = 0; i < 4096; ++i) {
      tether::can::RxFrame rx{};
      if (bus.receive(rx, 0) != tether::can::BusStatus::Ok) return;
      clock.observe(rx.frame);
      on_frame(rx.frame);
    }
  }
  void drain(tether::can::Bus& bus) {
    drain(bus, [](const ::can_frame&) {});
  }
  // Waits up to sync_s wall seconds for the first valid SensorTime (returns at once if known).
  void sync(tether::can::Bus& bus, double sync_s) {
    const int64_t end = mono_ns() + static_cast<int64_t>(sync_s * 1e9);
    while (!g_stop && !clock.sim_time_s()) {
      const int64_t left = end - mono_ns();
      if (left <= 0) return;
      tether::can::RxFrame rx{};
      const tether::can::BusStatus s = bus.receive(rx, left < 50'000'000 ? left : 50'000'000);
      if (s == tether::can::BusStatus::Ok) clock.observe(rx.frame);
      else if (s != tether::can::BusStatus::Timeout) return;
    }
  }
  // Called after every send that put a frame on the bus.
  void sent() {
    if (sent_any) return;
    sent_any = true;
    first_sim_time_s = clock.sim_time_s();
    const std::string t = tether::can::gw::format_sim_time(first_sim_time_s);
    std::printf("tether-canutil %s: first frame sent at sim_t=%s%s\n", cmd, t.c_str(), first_sim_time_s ? " s" : "");
    std::fflush(stdout);
  }
  // The end of the summary line.
  std::string summary() const {
    if (!sent_any) return "; no frame sent";
    return "; first frame at sim_t=" + tether::can::gw::format_sim_time(first_sim_time_s) + (first_sim_time_s ? " s" : "");
  }
};

}  // namespace

int main(int argc, char** argv) {
  using namespace tether::can;
  CLI::App app{"tether-canutil: send/dump/replay/flood/spoof on any bus (vcan0, unix:NAME)"};
  app.require_subcommand(1);
  std::string spec;

  auto* send = app.add_subcommand("send", "send frames (cansend syntax)");
  std::vector<std::string> frames;
  int count = 1;
  double gap_ms = 0;
  send->add_option("bus", spec, "bus spec")->required();
  send->add_option("frames", frames, "frames, e.g. 123#DEADBEEF")->required();
  send->add_option("--count", count, "repeat the list N times")->check(CLI::Range(1, 100000000));
  send->add_option("--gap-ms", gap_ms, "pause between frames")->check(tether::cli::FiniteDecimal())->check(CLI::Range(0.0, 3.6e6));

  auto* dump = app.add_subcommand("dump", "print received frames");
  std::string log_path, id_text;
  long max_frames = 0;
  double duration_s = 0;
  dump->add_option("bus", spec, "bus spec")->required();
  dump->add_option("--log", log_path, "also write a candump -l log");
  dump->add_option("--count", max_frames, "stop after N frames (0: no limit)")->check(CLI::Range(0L, 1L << 40));
  dump->add_option("--duration-s", duration_s, "stop after S wall seconds (0: no limit)")->check(tether::cli::FiniteDecimal())->check(CLI::Range(0.0, 1e7));
  dump->add_option("--id", id_text, "only this identifier (hex, ID or ID/MASK)");
  bool quiet = false;
  dump->add_flag("--quiet", quiet, "print only the summary");

  auto* replay = app.add_subcommand("replay", "send the frames of a candump -l log");
  std::string replay_file;
  bool timed = false;
  int loops = 1;
  replay->add_option("bus", spec, "bus spec")->required();
  replay->add_option("file", replay_file, "candump -l log")->required();
  replay->add_option("--id", id_text, "only this identifier (hex, ID or ID/MASK)");
  replay->add_flag("--timed", timed, "keep the log's time gaps (default: --gap-ms)");
  replay->add_option("--gap-ms", gap_ms, "pause between frames when not --timed")->check(tether::cli::FiniteDecimal())->check(CLI::Range(0.0, 3.6e6));
  replay->add_option("--loop", loops, "play the log N times")->check(CLI::Range(1, 1000000));
  double sim_sync_s = 0;
  const char* sync_help = "wait up to S wall seconds for a SensorTime (0x112) before the first frame, so that "
                          "its simulation time is known (0: no wait)";
  replay->add_option("--sim-sync-s", sim_sync_s, sync_help)->check(tether::cli::FiniteDecimal())->check(CLI::Range(0.0, 3600.0));

  auto* flood = app.add_subcommand("flood", "babbling node: one identifier at a high rate");
  std::string flood_id;
  double rate_hz = 0;
  int len = 8;
  flood->add_option("bus", spec, "bus spec")->required();
  flood->add_option("--id", flood_id, "identifier (hex); low ids win arbitration")->required();
  flood->add_option("--rate-hz", rate_hz, "frames per second (0: as fast as possible)")->check(tether::cli::FiniteDecimal())->check(CLI::Range(0.0, 1e7));
  flood->add_option("--duration-s", duration_s, "stop after S wall seconds (0: until SIGINT)")->check(tether::cli::FiniteDecimal())->check(CLI::Range(0.0, 1e7));
  flood->add_option("--len", len, "payload length")->check(CLI::Range(0, 8));
  flood->add_option("--sim-sync-s", sim_sync_s, sync_help)->check(tether::cli::FiniteDecimal())->check(CLI::Range(0.0, 3600.0));

  auto* spoof = app.add_subcommand("spoof", "forge the next frame of an id with a wrong counter or data ID");
  std::string spoof_id, data_id_text;
  int counter_delta = 8;
  double timeout_s = 5;
  spoof->add_option("bus", spec, "bus spec")->required();
  spoof->add_option("--id", spoof_id, "identifier of an E2E frame (hex)")->required();
  spoof->add_option("--counter-delta", counter_delta, "added to the alive counter (0: repeated)")->check(CLI::Range(0, 15));
  spoof->add_option("--data-id", data_id_text, "compute the CRC over this data ID (hex) instead of the frame's own");
  spoof->add_option("--count", count, "forged frames to send (one per captured frame)")->check(CLI::Range(1, 1000000));
  spoof->add_option("--timeout-s", timeout_s, "give up when no frame of the id comes")->check(tether::cli::FiniteDecimal())->check(CLI::Range(0.01, 3600.0));
  spoof->add_option("--sim-sync-s", sim_sync_s,
                    "skip the frames of the id captured before a first SensorTime (0x112) was seen, for at most S "
                    "wall seconds (within --timeout-s), so that the first forged frame's simulation time is known (0: no wait)")
      ->check(tether::cli::FiniteDecimal())->check(CLI::Range(0.0, 3600.0));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::fprintf(stderr, "tether-canutil: %s (see --help)\n", e.what());
    return 2;
  }
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::string err;

  if (*send) {
    std::vector<::can_frame> fs;
    for (const auto& t : frames) {
      ::can_frame f{};
      if (!parse_frame_text(t, f, err)) {
        std::fprintf(stderr, "tether-canutil send: %s\n", err.c_str());
        return 2;
      }
      fs.push_back(f);
    }
    auto bus = open_or_die(spec);
    if (!bus) return 1;
    long sent = 0, failed = 0;
    int64_t next = mono_ns();
    for (int k = 0; k < count && !g_stop; ++k) {
      for (const auto& f : fs) {
        if (g_stop) break;
        (bus->send(f) == BusStatus::Ok ? sent : failed)++;
        next += static_cast<int64_t>(gap_ms * 1e6);
        if (gap_ms > 0) sleep_until(next);
      }
    }
    std::printf("tether-canutil send: %s: %ld frames sent, %ld failed\n", spec.c_str(), sent, failed);
    return failed ? 1 : 0;
  }

  uint32_t fid = 0, fmask = 0;
  if (!id_text.empty() && !parse_id(id_text, fid, fmask, err)) {
    std::fprintf(stderr, "tether-canutil: %s\n", err.c_str());
    return 2;
  }

  if (*dump) {
    auto bus = open_or_die(spec);
    if (!bus) return 1;
    CandumpWriter w;
    if (!log_path.empty() && !w.open(log_path)) {
      std::fprintf(stderr, "tether-canutil dump: %s\n", w.error().c_str());
      return 1;
    }
    const std::string chan = candump_channel_name(spec);
    const int64_t end = duration_s > 0 ? mono_ns() + static_cast<int64_t>(duration_s * 1e9) : INT64_MAX;
    long n = 0;
    while (!g_stop && mono_ns() < end && (max_frames == 0 || n < max_frames)) {
      RxFrame rx{};
      const BusStatus s = bus->receive(rx, 50'000'000);
      if (s == BusStatus::Timeout) continue;
      if (s != BusStatus::Ok) {
        std::fprintf(stderr, "tether-canutil dump: receive: %s\n", std::string(bus->last_error()).c_str());
        break;
      }
      if (!id_text.empty() && ((rx.frame.can_id & CAN_EFF_MASK & fmask) != (fid & fmask))) continue;
      ++n;
      if (w.is_open()) w.write(rx, chan);
      if (!quiet) {
        std::printf("%s\n", format_candump_line(rx.timestamp_ns, chan, rx.frame).c_str());
        std::fflush(stdout);
      }
    }
    w.close();
    std::printf("tether-canutil dump: %s: %ld frames%s%s\n", spec.c_str(), n, log_path.empty() ? "" : " logged to ",
                log_path.c_str());
    return 0;
  }

  if (*replay) {
    CandumpLog log = read_candump_log(replay_file);
    if (!log.io_ok) {
      std::fprintf(stderr, "tether-canutil replay: %s\n", log.io_error.c_str());
      return 1;
    }
    if (log.error_count > 0) {
      std::fprintf(stderr, "tether-canutil replay: %s line %zu: %s (%zu bad lines)\n", replay_file.c_str(),
                   log.errors.front().line, log.errors.front().message.c_str(), log.error_count);
      return 2;
    }
    auto bus = open_or_die(spec);
    if (!bus) return 1;
    ::can_filter st_flt{kSensorTimeId, kExactMatch};
    bus->set_filters(std::span<const ::can_filter>(&st_flt, 1));
    InjectionClock ic{"replay"};
    ic.sync(*bus, sim_sync_s);
    long sent = 0, failed = 0;
    for (int l = 0; l < loops && !g_stop; ++l) {
      const int64_t start = mono_ns();
      const int64_t t0 = log.entries.empty() ? 0 : log.entries.front().timestamp_ns;
      int64_t next = start;
      for (const auto& e : log.entries) {
        if (g_stop) break;
        if (!id_text.empty() && ((e.frame.can_id & CAN_EFF_MASK & fmask) != (fid & fmask))) continue;
        if (timed) sleep_until(start + (e.timestamp_ns - t0));
        ic.drain(*bus);
        if (bus->send(e.frame) == BusStatus::Ok) {
          ++sent;
          ic.sent();
        } else {
          ++failed;
        }
        if (!timed && gap_ms > 0) sleep_until(next += static_cast<int64_t>(gap_ms * 1e6));
      }
    }
    std::printf("tether-canutil replay: %s: %ld frames of %s sent, %ld failed%s\n", spec.c_str(), sent,
                replay_file.c_str(), failed, ic.summary().c_str());
    return 0;
  }

  if (*flood) {
    uint32_t id = 0, mask = 0;
    if (!parse_id(flood_id, id, mask, err)) {
      std::fprintf(stderr, "tether-canutil flood: %s\n", err.c_str());
      return 2;
    }
    auto bus = open_or_die(spec);
    if (!bus) return 1;
    ::can_filter st_flt{kSensorTimeId, kExactMatch};
    bus->set_filters(std::span<const ::can_filter>(&st_flt, 1));
    InjectionClock ic{"flood"};
    ic.sync(*bus, sim_sync_s);
    ::can_frame f{};
    f.can_id = id > CAN_SFF_MASK ? (id | CAN_EFF_FLAG) : id;
    f.len = static_cast<uint8_t>(len);
    const int64_t start = mono_ns();
    const int64_t end = duration_s > 0 ? start + static_cast<int64_t>(duration_s * 1e9) : INT64_MAX;
    const int64_t period = rate_hz > 0 ? static_cast<int64_t>(1e9 / rate_hz) : 0;
    int64_t next = start;
    uint64_t sent = 0, full = 0, attempts = 0;
    while (!g_stop && mono_ns() < end) {
      for (int i = 0; i < len; ++i) f.data[i] = static_cast<uint8_t>(sent >> (8 * (i % 4)));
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
      else if (s != BusStatus::Ok) sleep_until(mono_ns() + 100'000);  // back off on a full queue
    }
    const double secs = static_cast<double>(mono_ns() - start) / 1e9;
    std::printf("tether-canutil flood: %s: id 0x%X, %llu frames in %.2f s (%.0f/s), %llu not sent "
                "(queue full), %llu peer drops%s\n",
                spec.c_str(), id, static_cast<unsigned long long>(sent), secs, static_cast<double>(sent) / secs,
                static_cast<unsigned long long>(full),
                static_cast<unsigned long long>(bus->counters().tx_peer_dropped), ic.summary().c_str());
    return 0;
  }

  if (*spoof) {
    uint32_t id = 0, mask = 0;
    if (!parse_id(spoof_id, id, mask, err)) {
      std::fprintf(stderr, "tether-canutil spoof: %s\n", err.c_str());
      return 2;
    }
    uint16_t own_id = 0;
    if (!tether::can::gw::catalogue_data_id(id, own_id)) {
      std::fprintf(stderr, "tether-canutil spoof: 0x%X is not an E2E-protected catalogue frame\n", id);
      return 2;
    }
    uint16_t data_id = own_id;
    if (!data_id_text.empty()) {
      uint32_t d = 0, m = 0;
      if (!parse_id(data_id_text, d, m, err) || d > 0xFFFF) {
        std::fprintf(stderr, "tether-canutil spoof: bad --data-id '%s' (hex, 16 bits)\n", data_id_text.c_str());
        return 2;
      }
      data_id = static_cast<uint16_t>(d);
    }
    auto bus = open_or_die(spec);
    if (!bus) return 1;
    // The frames of the id to forge, and SensorTime for the simulation time of the injection.
    const ::can_filter flt[2] = {{id, kExactMatch}, {kSensorTimeId, kExactMatch}};
    bus->set_filters(std::span<const ::can_filter>(flt, 2));
    InjectionClock ic{"spoof"};
    std::deque<::can_frame> captured;  // frames of the id received, not yet forged
    auto route = [&](const ::can_frame& f) {
      if (!tether::can::filter_matches(flt[0], f.can_id)) return;
      if (captured.size() >= 1024) captured.pop_front();
      captured.push_back(f);
    };
    int forged = 0;
    const int64_t t_open = mono_ns();
    const int64_t deadline = t_open + static_cast<int64_t>(timeout_s * 1e9);
    const int64_t sync_end = t_open + static_cast<int64_t>(sim_sync_s * 1e9);
    while (!g_stop && forged < count && mono_ns() < deadline) {
      if (captured.empty()) {
        RxFrame rx{};
        if (bus->receive(rx, 50'000'000) != BusStatus::Ok) continue;
        ic.clock.observe(rx.frame);
        route(rx.frame);
        continue;
      }
      ic.drain(*bus, route);  // the newest simulation time before the frame goes out
      if (!ic.clock.sim_time_s() && mono_ns() < sync_end) {
        captured.clear();  // --sim-sync-s: not yet synchronised, wait for the next frame of the id
        continue;
      }
      ::can_frame f = captured.front();
      captured.pop_front();
      tether::can::gw::rewrite_e2e(f, counter_delta, data_id);
      if (bus->send(f) == BusStatus::Ok) {
        ++forged;
        ic.sent();
      }
    }
    std::printf("tether-canutil spoof: %s: %d forged frame(s) of 0x%X (counter %+d, CRC over data ID 0x%04X%s)%s\n",
                spec.c_str(), forged, id, counter_delta, data_id, data_id == own_id ? ", the frame's own" : ", wrong",
                ic.summary().c_str());
    if (forged != count) {
      std::fprintf(stderr, "tether-canutil spoof: only %d of %d frame(s) forged (no frame of 0x%X within %g s)\n",
                   forged, count, id, timeout_s);
      return 1;
    }
    return 0;
  }
  return 2;
}
