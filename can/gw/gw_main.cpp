// tether-gw: joins two CAN buses and applies impairments (see docs/faults.md).
//   tether-gw --a unix:ctl --b unix:plant [--rule "drop id=0x101 p=0.2"]... [--control PATH]
//   tether-gw ctl PATH COMMAND...        (talks to a running gateway)
// Signals: SIGINT/SIGTERM stop (counters summary), SIGUSR1 cuts both directions, SIGUSR2 restores.
// --json-summary FILE: the final counters as one JSON object (common/json.hpp): rx_ab, rx_ba,
// fwd_ab, fwd_ba, dropped_rule, dropped_cut, duplicated, delayed, reordered, flipped,
// queue_overflow, send_failed_ab, send_failed_ba.
// Errors: one line "tether-gw: error: ..."; exit 0 ok, 1 I/O or bus failure, 2 usage (ctl: 2
// when the gateway cannot be reached, 1 when it refused the command).
#include <poll.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "can/bus/bus.hpp"
#include "can/gw/control_socket.hpp"
#include "can/gw/gateway.hpp"
#include "can/gw/impair.hpp"
#include "common/cli_error.hpp"
#include "common/clock.hpp"
#include "common/cli_number.hpp"
#include "common/json.hpp"

namespace {

namespace cli = tether::cli;
constexpr const char* kProgram = "tether-gw";

volatile sig_atomic_t g_stop = 0;
volatile sig_atomic_t g_cut = 0;      // set by SIGUSR1
volatile sig_atomic_t g_restore = 0;  // set by SIGUSR2

void on_signal(int sig) {
  if (sig == SIGUSR1) g_cut = 1;
  else if (sig == SIGUSR2) g_restore = 1;
  else g_stop = 1;
}


std::string bus_line(const tether::can::Bus& b) {
  const auto& c = b.counters();
  return std::string(b.name()) + ": rx=" + std::to_string(c.rx_frames) + " tx=" + std::to_string(c.tx_frames) +
         " tx_queue_full=" + std::to_string(c.tx_queue_full) + " tx_peer_dropped=" + std::to_string(c.tx_peer_dropped) +
         " rx_dropped=" + std::to_string(c.rx_dropped) + " tx_retained=" + std::to_string(c.tx_retained) +
         " tx_resent=" + std::to_string(c.tx_resent);
}

tether::Json summary_json(const tether::can::gw::GwCounters& c, const tether::can::gw::GatewayCounters& gc) {
  tether::Json j;
  j["rx_ab"] = c.rx[0];
  j["rx_ba"] = c.rx[1];
  j["fwd_ab"] = c.fwd[0];
  j["fwd_ba"] = c.fwd[1];
  j["dropped_rule"] = c.dropped_rule;
  j["dropped_cut"] = c.dropped_cut;
  j["duplicated"] = c.duplicated;
  j["delayed"] = c.delayed;
  j["reordered"] = c.reordered;
  j["flipped"] = c.flipped;
  j["queue_overflow"] = c.queue_overflow;
  j["send_failed_ab"] = gc.send_failed[0];
  j["send_failed_ba"] = gc.send_failed[1];
  return j;
}

struct CtlCmd {
  std::string path;
  std::vector<std::string> words;
  int timeout_ms = 2000;
};

CLI::App* add_ctl(CLI::App& app, CtlCmd& c) {
  auto* ctl = app.add_subcommand("ctl", "send one command to a running gateway and print the reply");
  ctl->add_option("path", c.path, "control socket path")->required();
  ctl->add_option("command", c.words, "add RULE | del N | clear | cut [ab|ba] | restore [ab|ba] | stats | rules")
      ->required();
  ctl->add_option("--timeout-ms", c.timeout_ms, "reply timeout")->check(CLI::Range(1, 60000));
  ctl->prefix_command();  // "add drop id=..." words are passed through untouched
  return ctl;
}

int run_ctl(const CtlCmd& c) {
  std::string cmd;
  for (const auto& w : c.words) cmd += (cmd.empty() ? "" : " ") + w;
  std::string reply, err;
  if (!tether::can::gw::control_request(c.path, cmd, c.timeout_ms, reply, err)) {
    cli::print_error(kProgram, "ctl: " + err);
    return cli::kExitUsage;
  }
  std::printf("%s\n", reply.c_str());
  return reply.rfind("ok", 0) == 0 ? cli::kExitOk : cli::kExitIo;
}

struct GatewayOptions {
  std::string spec_a, spec_b, control_path, json_path;
  std::vector<std::string> rule_texts, at_texts;
  uint64_t seed = 1;
  size_t max_queue = 4096;
  double stats_every_s = 0;
  bool start_cut = false;
};

void add_gateway_options(CLI::App& app, GatewayOptions& o) {
  app.add_option("--a", o.spec_a, "bus A (vcan0, unix:NAME)");
  app.add_option("--b", o.spec_b, "bus B");
  app.add_option("--rule", o.rule_texts, "impairment rule, repeatable (\"drop id=0x101 p=0.2\")");
  app.add_option("--at", o.at_texts, "scheduled frame, repeatable: \"AT_SIM_S ab|ba FRAME\" (sent when the bus's "
                 "SensorTime reaches AT_SIM_S)");
  app.add_option("--seed", o.seed, "RNG seed for probabilistic rules (decimal, 0..2^64-1)")
      ->check(cli::DecimalUnsigned());
  app.add_option("--max-queue", o.max_queue, "bounded delay queue, frames")->check(CLI::Range(1, 1 << 20));
  app.add_option("--control", o.control_path,
                 "AF_UNIX datagram control socket path (mode 0600, this user only; an existing file "
                 "is replaced only if it is a stale socket of this user)");
  app.add_option("--stats-every-s", o.stats_every_s, "print counters every S wall seconds (0: never)")
      ->check(cli::FiniteDecimal())
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("--json-summary", o.json_path, "write the final counters as one JSON object");
  app.add_flag("--cut", o.start_cut, "start with the link cut (both directions)");
}

// Checks the options and loads the rules and scheduled frames into imp; -1 to go on, else the
// exit code (printed).
int configure(const GatewayOptions& o, tether::can::gw::Impairer& imp) {
  namespace gw = tether::can::gw;
  if (o.spec_a.empty() || o.spec_b.empty())
    return cli::usage_error(kProgram, "--a SPEC and --b SPEC are required (e.g. --a unix:ctl --b unix:plant)");
  if (o.spec_a == o.spec_b)
    return cli::usage_error(kProgram, "--a and --b are the same bus '" + o.spec_a + "': that would loop every frame");
  for (const auto& t : o.rule_texts) {
    gw::Rule r;
    std::string err;
    if (!gw::parse_rule(t, r, err)) return cli::usage_error(kProgram, "--rule '" + t + "': " + err);
    if (imp.add_rule(r) == 0)
      return cli::usage_error(kProgram, "more than " + std::to_string(gw::Impairer::kMaxRules) + " --rule options");
  }
  for (const auto& t : o.at_texts) {
    gw::Scheduled sch;
    std::string err;
    if (!gw::parse_scheduled(t, sch, err)) return cli::usage_error(kProgram, "--at '" + t + "': " + err);
    if (!imp.schedule(sch))
      return cli::usage_error(kProgram, "more than " + std::to_string(gw::Impairer::kMaxScheduled) + " --at options");
  }
  return -1;
}

int run_gateway(const GatewayOptions& o) {
  using namespace tether::can;
  gw::Impairer imp(o.seed, o.max_queue);
  if (const int rc = configure(o, imp); rc >= 0) return rc;
  auto a = open_bus(o.spec_a);
  if (!a.bus) {
    cli::print_error(kProgram, "bus A: " + a.error);
    return cli::kExitIo;
  }
  auto b = open_bus(o.spec_b);
  if (!b.bus) {
    cli::print_error(kProgram, "bus B: " + b.error);
    return cli::kExitIo;
  }
  gw::ControlServer server;
  if (!o.control_path.empty()) {
    std::string err;
    if (!server.open(o.control_path, err)) {
      cli::print_error(kProgram, err);
      return cli::kExitIo;
    }
  }
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  for (int s : {SIGINT, SIGTERM, SIGUSR1, SIGUSR2}) sigaction(s, &sa, nullptr);
  if (o.start_cut) imp.set_cut(gw::DirSel::Both, true, tether::monotonic_ns());

  gw::Gateway gateway(*a.bus, *b.bus, imp);
  std::printf("tether-gw: %s <-> %s, %zu scheduled frames, %zu rules, seed %llu%s%s (pid %d; stop: kill -INT %d)\n",
              o.spec_a.c_str(), o.spec_b.c_str(), imp.scheduled_pending(), imp.rules().size(),
              static_cast<unsigned long long>(o.seed), o.control_path.empty() ? "" : ", control ",
              o.control_path.c_str(), getpid(), getpid());
  for (const auto& e : imp.rules()) std::printf("tether-gw: rule #%d %s\n", e.handle, gw::format_rule(e.rule).c_str());
  std::fflush(stdout);

  const int64_t stats_ns = static_cast<int64_t>(o.stats_every_s * 1e9);
  int64_t next_stats = tether::monotonic_ns() + stats_ns;
  std::string request;
  while (!g_stop) {
    int64_t now = tether::monotonic_ns();
    if (g_cut) {
      g_cut = 0;
      imp.set_cut(gw::DirSel::Both, true, now);
      std::printf("tether-gw: link cut (SIGUSR1)\n");
      std::fflush(stdout);
    }
    if (g_restore) {
      g_restore = 0;
      imp.set_cut(gw::DirSel::Both, false, now);
      std::printf("tether-gw: link restored (SIGUSR2)\n");
      std::fflush(stdout);
    }
    while (server.read_request(request)) {
      const std::string rep = gw::handle_command(imp, request, now);
      server.reply(rep);
      if (request.rfind("stats", 0) != 0 && request.rfind("rules", 0) != 0) {
        std::printf("tether-gw: control '%s' -> %s\n", request.c_str(), rep.c_str());
        std::fflush(stdout);
      }
    }
    gateway.pump(now);
    if (stats_ns > 0 && now >= next_stats) {
      next_stats += stats_ns;
      std::printf("tether-gw: %s\n", imp.counters_line().c_str());
      std::fflush(stdout);
    }
    int64_t wait_ns = gateway.retained() > 0 ? 1'000'000 : 50'000'000;  // retry what a full receiver refused
    if (auto due = imp.next_due_ns()) wait_ns = std::min(wait_ns, std::max<int64_t>(*due - tether::monotonic_ns(), 0));
    pollfd fds[3] = {{a.bus->poll_fd(), POLLIN, 0}, {b.bus->poll_fd(), POLLIN, 0}, {server.fd(), POLLIN, 0}};
    const timespec ts = tether::to_timespec(wait_ns);
    if (ppoll(fds, server.fd() >= 0 ? 3 : 2, &ts, nullptr) < 0 && errno != EINTR) {
      cli::print_error(kProgram, std::string("poll: ") + std::strerror(errno));
      break;
    }
  }
  const auto& gc = gateway.counters();
  std::printf("tether-gw: stopped; %s send_failed_ab=%llu send_failed_ba=%llu queued_lost=%zu\n",
              imp.counters_line().c_str(), static_cast<unsigned long long>(gc.send_failed[0]),
              static_cast<unsigned long long>(gc.send_failed[1]), imp.queued());
  std::printf("tether-gw: %s | %s\n", bus_line(*a.bus).c_str(), bus_line(*b.bus).c_str());
  for (const auto& e : imp.rules())
    std::printf("tether-gw: rule #%d %s matched=%llu applied=%llu\n", e.handle, gw::format_rule(e.rule).c_str(),
                static_cast<unsigned long long>(e.matched), static_cast<unsigned long long>(e.applied));
  std::fflush(stdout);
  if (!o.json_path.empty()) {
    std::string err;
    if (!tether::write_json_file(o.json_path, summary_json(imp.counters(), gc), err)) {
      cli::print_error(kProgram, err);
      return cli::kExitIo;
    }
  }
  return cli::kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tether-gw: CAN gateway between two buses with per-identifier impairments", kProgram};
  GatewayOptions gw;
  CtlCmd ctl;
  add_gateway_options(app, gw);
  CLI::App* ctl_app = add_ctl(app, ctl);
  if (const int rc = cli::parse_or_exit_code(app, argc, argv, kProgram); rc >= 0) return rc;
  if (*ctl_app) {
    const auto rest = ctl_app->remaining();
    ctl.words.insert(ctl.words.end(), rest.begin(), rest.end());
    return run_ctl(ctl);
  }
  return run_gateway(gw);
}
