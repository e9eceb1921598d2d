// Command lines of tether-fw and tether-cmd: every malformed input gives one line and exit 2,
// never a crash; valid input parses; tether-cmd against an in-process controller over mem:.
#include <gtest/gtest.h>

#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "can/bus/bus.hpp"
#include "can/bus/pump.hpp"
#include "common/json.hpp"
#include "firmware/cmd_app.hpp"
#include "firmware/fw_app.hpp"
#include "firmware/fw_node.hpp"
#include "firmware/rate_loop.hpp"

namespace tether::fw {
namespace {

ParseResult parse(std::vector<std::string> args, FwOptions& o) {
  args.insert(args.begin(), "tether-fw");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  return parse_fw_args(static_cast<int>(argv.size()), argv.data(), o);
}

TEST(FwCli, DefaultsAndAFullValidCommandLine) {
  FwOptions o;
  ParseResult r = parse({}, o);
  ASSERT_TRUE(r.run) << r.message;
  EXPECT_EQ(o.bus, "vcan0");
  EXPECT_EQ(o.mode, ModeRequest::Standby);
  EXPECT_FALSE(o.lockstep);
  r = parse({"--bus", "unix:rig", "--lockstep", "--time-scale", "1000", "--target", "-20",
             "--wn", "2e-4", "--zeta", "1.5", "--mode", "maneuver", "--duration-s", "3600",
             "--set", "controller.period_s=2", "--stale-cycles", "5", "--recover-cycles", "4"},
            o);
  ASSERT_TRUE(r.run) << r.message;
  EXPECT_EQ(o.bus, "unix:rig");
  EXPECT_TRUE(o.lockstep);
  EXPECT_DOUBLE_EQ(o.time_scale, 1000.0);
  EXPECT_DOUBLE_EQ(o.params.controller.target_deg, -20.0);
  EXPECT_DOUBLE_EQ(o.params.controller.wn_rad_s, 2e-4);
  EXPECT_DOUBLE_EQ(o.params.controller.zeta, 1.5);
  EXPECT_DOUBLE_EQ(o.params.controller.period_s, 2.0);
  EXPECT_EQ(o.mode, ModeRequest::Maneuver);
  EXPECT_DOUBLE_EQ(o.duration_s, 3600.0);
  EXPECT_EQ(o.limits.stale_cycles, 5u);
  EXPECT_EQ(o.limits.recover_cycles, 4u);
}

TEST(FwCli, CpuTakesOneOfTheProcesssCpus) {
  cpu_set_t set;
  CPU_ZERO(&set);
  ASSERT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  int cpu = 0;
  while (!CPU_ISSET(cpu, &set)) ++cpu;
  FwOptions o;
  const ParseResult r = parse({"--cpu", std::to_string(cpu), "--rt", "--rt-priority", "70"}, o);
  ASSERT_TRUE(r.run) << r.message;
  EXPECT_EQ(o.cpu, cpu);
  EXPECT_TRUE(o.rt);
  EXPECT_EQ(o.rt_priority, 70);
  FwOptions d;
  ASSERT_TRUE(parse({}, d).run);
  EXPECT_EQ(d.cpu, -1);  // not pinned unless asked
  EXPECT_EQ(d.rt_priority, 80);
}

TEST(FwCli, SliceDefaultsTo100UsAndTakesZeroOrTheKernelsRange) {
  FwOptions d;
  ASSERT_TRUE(parse({}, d).run);
  EXPECT_EQ(d.slice_us, 100);
  for (const char* v : {"0", "100", "100000"}) {
    FwOptions o;
    const ParseResult r = parse({"--slice-us", v}, o);
    ASSERT_TRUE(r.run) << v << ": " << r.message;
    EXPECT_EQ(o.slice_us, std::stoll(v));
  }
}

TEST(FwCli, SpinIsOffWithoutRtAndTheParamsDefaultWithRtWhereThePeriodAllows) {
  FwOptions d;
  ASSERT_TRUE(parse({"--time-scale", "100"}, d).run);
  EXPECT_EQ(d.spin_us, -1);
  EXPECT_EQ(d.spin_ns, 0) << "without --rt the plain sleep";
  FwOptions rt100;
  ASSERT_TRUE(parse({"--time-scale", "100", "--rt"}, rt100).run);
  EXPECT_EQ(rt100.spin_ns, int64_t{rt100.params.controller.rt_spin_us} * 1000);
  EXPECT_GT(rt100.spin_ns, 0);
  FwOptions rt1k;
  ASSERT_TRUE(parse({"--time-scale", "1000", "--rt"}, rt1k).run);
  EXPECT_EQ(rt1k.spin_ns, 0) << "the default spin is more than a tenth of 1 ms";
  FwOptions flag;
  ASSERT_TRUE(parse({"--time-scale", "1000", "--spin-us", "50"}, flag).run);
  EXPECT_EQ(flag.spin_ns, 50'000);
  FwOptions set;
  ASSERT_TRUE(parse({"--time-scale", "100", "--rt", "--set", "controller.rt_spin_us=0"}, set).run);
  EXPECT_EQ(set.spin_ns, 0);
  FwOptions lockstep;
  ASSERT_TRUE(parse({"--lockstep", "--rt"}, lockstep).run);
  EXPECT_EQ(lockstep.spin_ns, 0) << "lockstep does not sleep to deadlines";
}

TEST(FwCli, HelpExitsZeroWithTheUsage) {
  FwOptions o;
  const ParseResult r = parse({"--help"}, o);
  EXPECT_FALSE(r.run);
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.message.find("--lockstep"), std::string::npos);
}

TEST(FwCli, MalformedInputGivesOneLineAndExitTwo) {
  const std::vector<std::vector<std::string>> bad = {
      {"--time-scale", "0"},
      {"--time-scale", "-5"},
      {"--time-scale", "nan"},
      {"--time-scale", "fast"},
      {"--time-scale", "1e12"},
      {"--time-scale", "3e6"},  // period below 1 us
      {"--target", "-90"},      // no finite equilibrium resistance
      {"--target", "45"},       // would need a negative resistance
      {"--target", "-88.5"},    // unstable equilibrium
      {"--target", "500"},
      {"--target", "inf"},
      {"--target", ""},
      {"--wn", "0"},
      {"--wn", "1"},
      {"--wn", "-1e-4"},
      {"--zeta", "0"},
      {"--zeta", "abc"},
      {"--mode", "fly"},
      {"--mode", "safe"},  // not an initial mode
      {"--duration-s", "-1"},
      {"--step-timeout-s", "0"},
      {"--heartbeat-timeout-s", "0.1"},
      {"--rt-priority", "0"},
      {"--slice-us", "50"},      // below the kernel's 100 us minimum
      {"--slice-us", "100001"},  // above its 100 ms maximum
      {"--slice-us", "-100"},
      {"--slice-us", "0x100"},
      {"--slice-us", "18446744073709551615"},
      {"--spin-us", "-1"},
      {"--spin-us", "100001"},  // above the 100 ms maximum
      {"--spin-us", "0x10"},
      {"--spin-us", "abc"},
      {"--spin-us", ""},
      {"--spin-us", "18446744073709551615"},
      {"--spin-us", "1000", "--time-scale", "1000"},  // not shorter than the 1 ms period
      {"--set", "controller.rt_spin_us=100001"},
      {"--set", "controller.rt_spin_us=1.5"},
      {"--cpu", "-1"},
      {"--cpu", "4096"},  // beyond CPU_SETSIZE
      {"--cpu", "x"},
      {"--cpu", ""},
      {"--stale-cycles", "0"},
      {"--recover-cycles", "-3"},
      {"--log-level", "loud"},
      {"--set", "controller.nope=1"},
      {"--set", "controller.period_s=0"},
      {"--set", "garbage"},
      {"--config", "/nonexistent/fw.toml"},
      {"--bus", ""},
      {"--unknown-flag"},
      {"positional"},
      {"--lockstep", "--set", "controller.period_s=2000"},
      // SimStep carries dt in whole ms: another lockstep period would hang the run.
      {"--lockstep", "--set", "controller.period_s=1.0005", "--set", "sensor.period_s=1.0005"},
  };
  for (const auto& args : bad) {
    FwOptions o;
    const ParseResult r = parse(args, o);
    std::string joined;
    for (const auto& a : args) joined += a + " ";
    EXPECT_FALSE(r.run) << joined;
    EXPECT_EQ(r.exit_code, 2) << joined;
    EXPECT_EQ(r.message.rfind("tether-fw: error: ", 0), 0u) << joined << "-> " << r.message;
    EXPECT_EQ(r.message.find('\n'), std::string::npos) << joined << "-> " << r.message;
  }
}

TEST(FwCli, ConfigFileErrorsAreOneLine) {
  char path[] = "/tmp/tether_fw_cli_XXXXXX";
  const int fd = mkstemp(path);
  ASSERT_GE(fd, 0);
  const char text[] = "[controller]\nwn_rad_s = \"fast\"\n";
  ASSERT_EQ(write(fd, text, sizeof text - 1), static_cast<ssize_t>(sizeof text - 1));
  close(fd);
  FwOptions o;
  const ParseResult r = parse({"--config", path}, o);
  unlink(path);
  EXPECT_FALSE(r.run);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.message.find('\n'), std::string::npos) << r.message;
}

// tether-cmd, capturing its output.
struct CmdResult {
  int code;
  std::string out, err;
};
CmdResult cmd(std::vector<std::string> args) {
  args.insert(args.begin(), "tether-cmd");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  std::FILE* out = std::tmpfile();
  std::FILE* err = std::tmpfile();
  std::atomic<bool> stop{false};
  CmdResult r;
  r.code = run_cmd(static_cast<int>(argv.size()), argv.data(), stop, out, err);
  for (auto [f, s] : {std::pair{out, &r.out}, std::pair{err, &r.err}}) {
    std::rewind(f);
    char buf[4096];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s->append(buf, n);
    std::fclose(f);
  }
  return r;
}

// Polls `tether-cmd status --json` until `ready` holds, for at most deadline_s of wall time:
// the controller thread runs on the wall clock, and a loaded host delays its first cycles and
// the frames of one status (the estimate frame may follow the others by a scheduler slice).
// ok false: the deadline expired; last is the newest status (or the error) for the message.
struct PolledStatus {
  bool ok = false;
  Json status;
  std::string last;
};

template <class Ready>
PolledStatus poll_status_until(const std::string& bus, Ready ready, double deadline_s = 20.0) {
  PolledStatus p;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(deadline_s);
  while (std::chrono::steady_clock::now() < end) {
    const CmdResult r = cmd({"--bus", bus, "status", "--json"});
    p.last = r.code == 0 ? r.out : r.err;
    if (r.code == 0) {
      p.status = Json::parse(r.out);
      if (ready(p.status)) {
        p.ok = true;
        return p;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return p;
}

bool in_hold(const Json& st) { return st.value("mode", "") == "hold"; }
bool in_hold_with_estimate(const Json& st) {
  return st.value("mode", "") == "hold" && st.value("estimator_state", "none") != "none";
}

TEST(CmdCli, MalformedInputGivesOneLineAndExitTwo) {
  const std::vector<std::vector<std::string>> bad = {
      {},
      {"fly"},
      {"target"},
      {"target", "abc"},
      {"target", "nan"},
      {"target", "-180"},
      {"target", "181"},
      {"mode"},
      {"mode", "fast"},
      {"gains", "--wn", "1.7e-4"},
      {"gains", "--wn", "0", "--zeta", "1"},
      {"gains", "--wn", "1e-2", "--zeta", "1"},  // beyond the frame's 6.55e-3
      {"gains", "--wn", "1.7e-4", "--zeta", "-1"},
      {"--timeout-s", "0", "status"},
      {"--timeout-s", "x", "status"},
      {"status", "--interval-s", "-1"},
      {"status", "extra"},
      {"law"},
      {"law", "foo"},
      {"law", "pid"},
      {"law", "mintime", "--target", "abc"},
      {"law", "mintime", "--target", "-180"},
      {"law", "eq13", "--target", "nan"},
      {"law", "mintime", "eq13"},
  };
  for (const auto& args : bad) {
    const CmdResult r = cmd(args);
    std::string joined;
    for (const auto& a : args) joined += a + " ";
    EXPECT_EQ(r.code, 2) << joined << "-> " << r.err;
    EXPECT_EQ(r.err.rfind("tether-cmd: error: ", 0), 0u) << joined << "-> " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << joined << "-> " << r.err;
  }
}

TEST(CmdCli, BadBusIsARuntimeErrorNotACrash) {
  const CmdResult r = cmd({"--bus", "unix:../bad", "status"});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

// A controller on a mem: bus served by a thread: it runs the real Controller and FwNode at
// 100 Hz wall with a synthetic healthy sensor stream.
struct ControllerThread {
  std::string bus;
  std::atomic<bool> stop{false};
  std::thread th;
  explicit ControllerThread(std::string b) : bus(std::move(b)) {
    th = std::thread([this] { run(); });
  }
  ~ControllerThread() {
    stop = true;
    th.join();
  }
  void run() {
    auto b = can::open_bus(bus);
    auto plant_side = can::open_bus(bus);
    ASSERT_TRUE(b.bus && plant_side.bus);
    FwNode node(NodeConfig{}, monotonic_now_ns());
    can::BusPump pump(*b.bus);
    Params p;
    p.estimator.enabled = 0;  // the samples below stay at rest whatever is commanded
    const Physics ph{p};
    Controller ctl(ph, SafetyParams{}, ModeRequest::Hold);
    can::E2ESenderState ta, tr, tt;
    uint16_t k = 0;
    while (!stop) {
      // The plant side publishes sample k at rest at -82.82 deg.
      can::SensorAngle a;
      a.sample_counter = k;
      a.theta_rad = deg_to_rad(-82.82);
      can::SensorRate rr;
      rr.sample_counter = k;
      can::SensorTime t;
      t.sample_counter = k;
      t.sim_time_s = k;
      ::can_frame f{};
      can::encode(a, ta, f);
      plant_side.bus->send(f);
      can::encode(rr, tr, f);
      plant_side.bus->send(f);
      can::encode(t, tt, f);
      plant_side.bus->send(f);
      ++k;
      const int64_t now = monotonic_now_ns();
      pump.receive(0, [&](const can::RxFrame& rx) { node.on_frame(rx.frame, now); });
      can::OperatorCommand c;
      while (node.pop_operator(c)) ctl.request(to_request(c));
      can::OperatorLaw l;
      while (node.pop_law(l)) ctl.request(to_request(l));
      SensedInput in = node.take_input(now);
      in.plant_alive = true;
      const ControllerOutput o = ctl.step(in, 1.0);
      node.send_status(o, 0, 0);
      pump.send(node.outbox(), 0);
      node.clear_outbox();
      can::RxFrame junk{};
      while (plant_side.bus->receive(junk, 0) == can::BusStatus::Ok) {
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
};

TEST(CmdCli, StatusTargetModeAgainstARunningController) {
  const std::string bus = "mem:cmdcli";
  ControllerThread ctl(bus);
  const PolledStatus ready = poll_status_until(bus, in_hold);  // past BOOT -> STANDBY -> HOLD
  ASSERT_TRUE(ready.ok) << "no status in hold within 20 s: " << ready.last;
  CmdResult r = cmd({"--bus", bus, "status"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("mode=hold"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("target_deg=-14.08"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("res_u_cmd_ohm=545.38"), std::string::npos) << r.out;

  r = cmd({"--bus", bus, "status", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.front(), '{');
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << "one JSON line: " << r.out;
  const Json st = Json::parse(r.out);
  EXPECT_EQ(st["mode"], "hold") << r.out;
  for (const char* key : {"mode", "target_deg", "res_u_cmd_ohm", "res_u_unclamped_ohm", "saturation",
                          "fault_flags", "faults", "cycle_slips", "worst_exec_us", "uptime_s",
                          "heartbeat_seen"}) {
    EXPECT_TRUE(st.contains(key)) << key << " in " << r.out;
  }

  r = cmd({"--bus", bus, "target", "-20"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("confirmed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("target_deg=-20.0000"), std::string::npos) << r.out;

  r = cmd({"--bus", bus, "--timeout-s", "0.5", "target", "-90"});
  EXPECT_EQ(r.code, 1) << "the controller rejects an infeasible target";
  EXPECT_NE(r.err.find("not confirmed"), std::string::npos) << r.err;

  r = cmd({"--bus", bus, "mode", "maneuver"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("mode=maneuver"), std::string::npos) << r.out;

  r = cmd({"--bus", bus, "gains", "--wn", "2e-4", "--zeta", "1"});
  EXPECT_EQ(r.code, 0) << r.err;

  r = cmd({"--bus", bus, "mode", "safe"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("mode=safe"), std::string::npos) << r.out;
}

TEST(CmdCli, LawAndTheEstimateAgainstARunningController) {
  const std::string bus = "mem:cmdcli-law";
  ControllerThread ctl(bus);
  // past BOOT -> STANDBY -> HOLD, and a status joined with its estimate frame
  const PolledStatus ready = poll_status_until(bus, in_hold_with_estimate);
  ASSERT_TRUE(ready.ok) << "no status in hold with its estimate within 20 s: " << ready.last;
  const Json& st = ready.status;
  const std::string& text = ready.last;
  EXPECT_EQ(st["law"], "eq13") << text;
  for (const char* key : {"estimator_state", "theta_hat_deg", "sigma_theta_deg", "bias_hat_deg", "res_i_hat_ohm"}) {
    EXPECT_TRUE(st.contains(key)) << key << " in " << text;
  }
  const std::string es = st["estimator_state"].get<std::string>();
  EXPECT_TRUE(es == "off" || es == "estimating") << "the estimate frame's state: " << text;

  CmdResult r = cmd({"--bus", bus, "law", "mintime"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("confirmed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("law=mintime"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("mode=hold"), std::string::npos) << r.out;

  r = cmd({"--bus", bus, "mode", "maneuver"});
  ASSERT_EQ(r.code, 0) << r.err;
  r = cmd({"--bus", bus, "--timeout-s", "0.6", "law", "eq13"});
  EXPECT_EQ(r.code, 1) << "a law change alone during a maneuver is refused";
  EXPECT_NE(r.err.find("refused during a maneuver"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("tether-cmd: error: not confirmed"), std::string::npos) << r.err;

  r = cmd({"--bus", bus, "law", "eq13", "--target", "-20"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("law=eq13"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("target_deg=-20.0000"), std::string::npos) << r.out;
}

TEST(CmdCli, NoControllerMeansExitOneAfterTheTimeout) {
  const CmdResult r = cmd({"--bus", "mem:cmd-empty", "--timeout-s", "0.2", "status"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no controller status"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace tether::fw
