// tether-fw's run loop in-process over the mem: bus, against a minimal lockstep plant thread
// built from the codec and common rk4_step (the lockstep rules of firmware/lockstep.hpp): the
// controller drives the steps,
// the run is the same as simulate_maneuver within the frames' quantization, telemetry rows are
// all there, and a stop request ends a real-time run cleanly with its summary.
#include <gtest/gtest.h>
#include <time.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "can/bus/bus.hpp"
#include "can/codec/messages.hpp"
#include "common/equilibria.hpp"
#include "common/json.hpp"
#include "common/simulate.hpp"
#include "firmware/fw_app.hpp"
#include "firmware/rate_loop.hpp"

namespace tether::fw {
namespace {

// Lockstep plant: sample k = state at k dt; applies setpoints on receipt; SimStep(k) with k ==
// current integrates one step and publishes k+1; re-publishes the current sample every 50 ms.
struct MiniPlant {
  std::string bus_name;
  double from_rad;
  bool lockstep;
  double time_scale;
  uint32_t dropout_from, dropout_to;  // samples in [from, to) publish telemetry only
  uint32_t forge_at = UINT32_MAX;      // from this sample on SensorTime carries forged_time_s
  double forged_time_s = 0.0;          //   (CRC-valid, in sequence: an attacker's frame)
  uint32_t forge_count = 1;            // consecutive samples forged from forge_at
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> steps{0};
  std::thread th;

  MiniPlant(std::string b, double from, bool ls, double scale = 1.0, uint32_t drop_from = 0,
            uint32_t drop_to = 0, uint32_t forge = UINT32_MAX, double forged_s = 0.0,
            uint32_t forge_n = 1)
      : bus_name(std::move(b)), from_rad(from), lockstep(ls), time_scale(scale),
        dropout_from(drop_from), dropout_to(drop_to), forge_at(forge), forged_time_s(forged_s),
        forge_count(forge_n) {
    th = std::thread([this] { run(); });
  }
  ~MiniPlant() {
    stop = true;
    th.join();
  }

  void run() {
    auto ob = can::open_bus(bus_name);
    ASSERT_TRUE(ob.bus) << ob.error;
    can::Bus& bus = *ob.bus;
    const Physics ph{Params{}};
    TetherState x{from_rad, 0.0};
    ResistorInput u{false, equilibrium_resistance(ph, from_rad).res_u_ohm};
    uint32_t k = 0;
    can::E2ESenderState ta, tr, tt, thb, tpe;
    can::E2EReceiverState rsp, rst;
    auto publish = [&] {
      ::can_frame f{};
      can::PlantElectrical pe;
      pe.sample_counter = static_cast<uint8_t>(k & 0xFFu);
      can::encode(pe, tpe, f);
      bus.send(f);
      if (k >= dropout_from && k < dropout_to) return;  // sensor dropout
      can::SensorAngle a{static_cast<uint16_t>(k), wrap_angle_rad(x.theta_rad)};
      can::encode(a, ta, f);
      bus.send(f);
      can::SensorRate r{static_cast<uint16_t>(k), x.rate_rad_s};
      can::encode(r, tr, f);
      bus.send(f);
      can::SensorTime t{static_cast<uint16_t>(k), 
                        k >= forge_at && k - forge_at < forge_count ? forged_time_s : k * 1.0};
      can::encode(t, tt, f);
      bus.send(f);
    };
    auto heartbeat = [&](can::NodeState st) {
      can::Heartbeat h;
      h.node = can::Node::Plant;
      h.state = st;
      ::can_frame f{};
      can::encode(h, thb, f);
      bus.send(f);
    };
    heartbeat(can::NodeState::BootUp);
    publish();
    int64_t t0 = monotonic_now_ns();
    int64_t next_pub = t0 + 50'000'000, next_hb = t0 + 1'000'000'000;
    // Real time: the clock starts at the controller's first frame (sample 0 repeated until
    // then), so that a controller slow to start on a loaded host misses no sample instants.
    bool clock_running = false;
    while (!stop) {
      can::RxFrame rx{};
      const can::BusStatus s = bus.receive(rx, 1'000'000);
      const int64_t now = monotonic_now_ns();
      if (now >= next_hb) {
        heartbeat(can::NodeState::Operational);
        next_hb += 1'000'000'000;
      }
      if (!lockstep && !clock_running && s == can::BusStatus::Ok) {
        clock_running = true;
        t0 = now;
      }
      if (!lockstep && clock_running) {
        // Real time: publish every sample instant passed.
        const auto target = static_cast<uint32_t>(time_scale * static_cast<double>(now - t0) / 1e9);
        while (k < target) {
          x = rk4_step(ph, k * 1.0, x, u, 1.0);
          ++k;
          publish();
        }
      }
      if (s != can::BusStatus::Ok) {
        if ((lockstep || !clock_running) && now >= next_pub) {
          publish();
          next_pub = now + 50'000'000;
        }
        continue;
      }
      const canid_t id = rx.frame.can_id;
      if (id == can::frame_spec(can::FrameId::ResistorSetpoint).can_id) {
        can::ResistorSetpoint sp;
        if (can::accepted(can::decode(rx.frame, rsp, sp))) u = ResistorInput{sp.open_circuit, sp.res_u_ohm};
      } else if (lockstep && id == can::frame_spec(can::FrameId::SimStep).can_id) {
        can::SimStep st;
        if (!can::accepted(can::decode(rx.frame, rst, st))) continue;
        if (st.step_index == k) {
          x = rk4_step(ph, k * 1.0, x, u, st.dt_s);
          ++k;
          ++steps;
          publish();
          next_pub = now + 50'000'000;
        } else if (st.step_index + 1 == k) {
          publish();
        }
      }
    }
  }
};

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The --json-summary file: one JSON object on one line.
Json summary(const std::string& path) {
  const std::string text = slurp(path);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
  return Json::parse(text);
}

double json_number(const Json& j, const std::string& key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::nan("");
}

// A real-time hold run at x100 (10 ms of wall per 1 s cycle) against a MiniPlant on `bus`.
FwOptions real_time_hold(const std::string& bus, const std::string& json) {
  FwOptions o;
  o.bus = bus;
  o.time_scale = 100.0;
  o.mode = ModeRequest::Hold;
  o.json_summary = json;
  o.log_level = "warn";
  return o;
}

// run_fw with a stop request after wall_ms of wall time (the signal path: reason "signal").
int run_fw_stop_requested_after(const FwOptions& o, int wall_ms) {
  std::atomic<bool> stop{false};
  std::thread stopper([&stop, wall_ms] {
    std::this_thread::sleep_for(std::chrono::milliseconds(wall_ms));
    stop = true;
  });
  const int rc = run_fw(o, stop);
  stopper.join();
  return rc;
}

// run_fw with a safety net: stopped after at most limit_s of wall time (the test then fails on
// the summary's reason, never hangs).
int run_fw_stopped_after(const FwOptions& o, double limit_s) {
  std::atomic<bool> stop{false};
  std::thread stopper([&stop, limit_s] {
    for (int i = 0; i < static_cast<int>(limit_s * 10.0) && !stop; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    stop = true;
  });
  const int rc = run_fw(o, stop);
  stop = true;
  stopper.join();
  return rc;
}

TEST(FwApp, LockstepRunMatchesSimulateManeuverAndRecordsEveryCycle) {
  const std::string bus = "mem:fwapp-lockstep";
  const std::string csv = "/tmp/tether_fw_app_" + std::to_string(::getpid()) + ".csv";
  const std::string json = csv + ".json";
  const double from = deg_to_rad(-82.82);
  MiniPlant plant(bus, from, true);
  FwOptions o;
  o.bus = bus;
  o.lockstep = true;
  o.mode = ModeRequest::Maneuver;
  o.duration_s = 7200.0;
  o.csv = csv;
  o.json_summary = json;
  o.log_level = "warn";
  // The raw-sample controller: simulate_maneuver's law on the samples (the estimator's path
  // differs from it by the filter's own error; the summary's keys without "estimator").
  o.params.estimator.enabled = 0;
  std::atomic<bool> stop{false};
  ASSERT_EQ(run_fw(o, stop), 0);

  const Json j = summary(json);
  EXPECT_EQ(j["reason"], "duration") << j;
  EXPECT_EQ(json_number(j, "final_time_s"), 7200.0);
  // The summary's keys, in their order (scripts and the campaign read them).
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.push_back(k);
  const std::vector<std::string> expected = {
      "reason", "bus", "lockstep", "time_scale", "cycles", "cycle_slips", "worst_exec_us",
      "saturated_s", "safe_s", "final_mode", "final_time_s", "final_theta_deg", "target_deg",
      "min_res_u_ohm", "max_res_u_ohm", "e2e_rejected", "e2e_some_lost", "faults", "safe_entries",
      "recoveries", "guard_trips", "actuator_reports", "actuator_mismatches", "foreign_frames",
      "stalls", "longest_stall_s", "safe_damping_cycles", "samples_used", "samples_rejected",
      "requests_accepted", "requests_rejected", "step_resends", "steps_without_sample",
      "plant_restarts", "heartbeat_losses", "csv_rows", "csv_rows_dropped", "telemetry_write_errors",
      "state_file_write_failures", "bus_rx_dropped",
      "bus_tx_queue_full", "bus_tx_errors", "wall_s", "physics", "time_jumps_ahead",
      "time_rereferences", "samples_not_reported", "law", "mintime_plans", "mintime_replans",
      "mintime_plan_failures", "law_requests_refused", "estimator_state",
      "step_resyncs", "ed_scale_corrections", "ed_scale", "ed_scale_estimate"};
  EXPECT_EQ(keys, expected);
  EXPECT_EQ(j["law_requests_refused"], 0) << j;
  // A clean run ends estimating with the estimator on, and says off without it.
  EXPECT_EQ(j["estimator_state"], j.contains("estimator") ? "estimating" : "off") << j;
  EXPECT_TRUE(j["physics"].is_array() && j["physics"].empty()) << j["physics"];
  EXPECT_EQ(j["e2e_rejected"].size(), 5u);
  EXPECT_EQ(j["faults"].size(), static_cast<size_t>(kFaultBitCount));
  EXPECT_EQ(json_number(j, "cycle_slips"), 0.0);
  EXPECT_EQ(json_number(j, "safe_entries"), 0.0) << j;
  EXPECT_EQ(json_number(j, "csv_rows_dropped"), 0.0);
  EXPECT_EQ(plant.steps.load(), 7200u);

  // One row per cycle: header + samples 0..7200.
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("t_s,ctrl_time_s,sample,theta_deg", 0), 0u);
  long rows = 0;
  std::string last;
  while (std::getline(in, line)) {
    ++rows;
    last = line;
  }
  EXPECT_EQ(rows, 7201);
  EXPECT_EQ(json_number(j, "csv_rows"), 7201.0);

  // MANEUVER from the second sample: the run is simulate_maneuver shifted by 1 s, within the
  // frames' quantization (theta 1e-7 rad, rate 1e-9 rad/s, Res_u 1e-3 Ohm).
  double theta_sim = 0;
  simulate_maneuver(
      Physics{Params{}}, from, deg_to_rad(-14.08), ControlGains::from(1.0, 1.7e-4), 7199.0, 1.0,
      [&theta_sim](const Sample& s) { theta_sim = s.x.theta_rad; }, 0.0);
  const double theta_fw = deg_to_rad(json_number(j, "final_theta_deg"));
  EXPECT_NEAR(theta_fw, theta_sim, 2e-6) << rad_to_deg(theta_fw) << " vs " << rad_to_deg(theta_sim);
  ::unlink(csv.c_str());
  ::unlink(json.c_str());
}

TEST(FwApp, LockstepKeepsSteppingThroughASensorDropoutAndRecovers) {
  // Both paths. The raw-sample controller: stale, SAFE, recovered. The estimator (the default):
  // the dropout (samples 100-150, the filter still unconverged: sigma(theta2) ~0.54 deg) is
  // coasted through under the FDI's start-up rule (firmware/fdi.hpp) and the sensor trusted again.
  for (const uint32_t estimator : {0u, 1u}) {
    const std::string bus = "mem:fwapp-dropout-" + std::to_string(estimator);
    const std::string json = "/tmp/tether_fw_app_drop_" + std::to_string(::getpid()) + ".json";
    MiniPlant plant(bus, deg_to_rad(-82.82), true, 1.0, 100, 150);
    FwOptions o;
    o.bus = bus;
    o.lockstep = true;
    o.mode = ModeRequest::Maneuver;
    o.duration_s = 400.0;
    o.json_summary = json;
    o.log_level = "warn";
    o.params.estimator.enabled = estimator;
    std::atomic<bool> stop{false};
    ASSERT_EQ(run_fw(o, stop), 0);
    const Json j = summary(json);
    EXPECT_EQ(j["reason"], "duration") << j;
    EXPECT_EQ(plant.steps.load(), 400u) << "no lockstep deadlock";
    EXPECT_EQ(json_number(j, "steps_without_sample"), 50.0) << j;
    EXPECT_EQ(j["final_mode"], "maneuver") << j;
    if (estimator == 0) {
      EXPECT_EQ(json_number(j, "safe_entries"), 1.0) << j;
      EXPECT_EQ(json_number(j, "recoveries"), 1.0) << j;
    } else {
      EXPECT_EQ(json_number(j, "safe_entries"), 0.0) << j;
      EXPECT_EQ(json_number(j["estimator"], "isolations"), 1.0) << j;
      EXPECT_EQ(json_number(j["estimator"], "fdi_recoveries"), 1.0) << j;
      EXPECT_GE(json_number(j["estimator"], "coast_cycles"), 47.0) << j;
      EXPECT_EQ(j["estimator_state"], "estimating") << j;
      // A lockstep dropout never runs ahead of the plant: no rewind (the key is always there).
      ASSERT_TRUE(j["estimator"].contains("estimator_rewinds")) << j;
      EXPECT_EQ(json_number(j["estimator"], "estimator_rewinds"), 0.0) << j;
      EXPECT_FALSE(j["estimator"].contains("torque_scale")) << "only with estimator.torque_scale = 1";
    }
    ::unlink(json.c_str());
  }
}

// One CRC-valid SensorTime far beyond --duration-s (sample 40, 1e6 s): the controller rejects
// it (time fault), and a rejected sample advances nothing: the run goes on to the real duration.
TEST(FwApp, AForgedFarFutureSampleTimeDoesNotEndARealTimeRun) {
  const std::string bus = "mem:fwapp-forged-rt";
  const std::string json = "/tmp/tether_fw_app_forged_rt_" + std::to_string(::getpid()) + ".json";
  // Real time: a cycle takes the newest sample, so a single forged one can be replaced by the
  // next before any cycle sees it on a loaded host; the attacker forges five in a row.
  MiniPlant plant(bus, deg_to_rad(-82.82), false, 100.0, 0, 0, 40, 1e6, 5);
  FwOptions o;
  o.bus = bus;
  o.time_scale = 100.0;
  o.mode = ModeRequest::Hold;
  o.duration_s = 150.0;
  o.json_summary = json;
  o.log_level = "warn";
  // The raw-sample controller: with the estimator, a host stall near the end (late samples, a
  // stale fault) isolates the sensors and leaves the last samples unused, so the final time
  // (the newest USED sample) lagged the duration by a few seconds under load. The time check
  // under test is the controller's, not the filter's (the lockstep twin runs with the filter).
  o.params.estimator.enabled = 0;
  EXPECT_EQ(run_fw_stopped_after(o, 10.0), 0);
  const Json j = summary(json);
  EXPECT_EQ(j["reason"], "duration") << j;
  // (A loaded host may skip a few samples or slip cycles: bounds, not exact values.)
  EXPECT_GE(json_number(j, "final_time_s"), 150.0) << j;
  EXPECT_LE(json_number(j, "final_time_s"), 160.0) << j;
  EXPECT_GE(json_number(j, "cycles") + json_number(j, "cycle_slips"), 140.0) << j;
  EXPECT_GE(j["faults"]["time"]["events"].get<double>(), 1.0) << j;
  ::unlink(json.c_str());
}

TEST(FwApp, AForgedFarFutureSampleTimeDoesNotEndOrJumpALockstepRun) {
  const std::string bus = "mem:fwapp-forged-ls";
  const std::string json = "/tmp/tether_fw_app_forged_ls_" + std::to_string(::getpid()) + ".json";
  const std::string csv = json + ".csv";
  MiniPlant plant(bus, deg_to_rad(-82.82), true, 1.0, 0, 0, 100, 1e6);
  FwOptions o;
  o.bus = bus;
  o.lockstep = true;
  o.mode = ModeRequest::Hold;
  o.duration_s = 300.0;
  o.json_summary = json;
  o.csv = csv;
  o.log_level = "warn";
  EXPECT_EQ(run_fw_stopped_after(o, 30.0), 0);
  const Json j = summary(json);
  EXPECT_EQ(j["reason"], "duration") << j;
  EXPECT_EQ(plant.steps.load(), 300u) << "every step, none skipped or jumped";
  EXPECT_EQ(json_number(j, "final_time_s"), 300.0) << j;
  // One time fault only: the forged time is not the reference, so the genuine sample after it
  // is plausible (it used to be a second time fault, "backwards"); never re-referenced.
  EXPECT_EQ(j["faults"]["time"]["cycles"].get<double>(), 1.0) << j;
  EXPECT_EQ(json_number(j, "time_jumps_ahead"), 1.0) << j;
  EXPECT_EQ(json_number(j, "time_rereferences"), 0.0) << j;
  EXPECT_GE(json_number(j, "samples_not_reported"), 1.0) << j;
  // The CSV reports accepted samples only: the forged 1e6 s is in no row.
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);  // header: t_s first
  ASSERT_EQ(line.rfind("t_s,", 0), 0u) << line;
  int rows = 0;
  double max_t = 0.0;
  while (std::getline(in, line)) {
    ++rows;
    max_t = std::max(max_t, std::strtod(line.c_str(), nullptr));
  }
  EXPECT_GT(rows, 300);
  EXPECT_EQ(max_t, 300.0) << "no row shows the forged time";
  ::unlink(csv.c_str());
  ::unlink(json.c_str());
}

// --csv on a full disk: every write error is counted (summary key telemetry_write_errors), the
// run ends with exit 1 and one error line.
TEST(FwApp, TelemetryWriteErrorsAreCountedAndGiveExitOne) {
  if (::access("/dev/full", W_OK) != 0) GTEST_FAIL() << "cannot run: no writable /dev/full";
  const std::string bus = "mem:fwapp-full";
  const std::string json = "/tmp/tether_fw_app_full_" + std::to_string(::getpid()) + ".json";
  MiniPlant plant(bus, deg_to_rad(-82.82), true);
  FwOptions o;
  o.bus = bus;
  o.lockstep = true;
  o.mode = ModeRequest::Hold;
  o.duration_s = 100.0;
  o.csv = "/dev/full";
  o.json_summary = json;
  o.log_level = "warn";
  std::atomic<bool> stop{false};
  testing::internal::CaptureStderr();
  const int rc = run_fw(o, stop);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(rc, 1);
  const Json j = summary(json);
  EXPECT_EQ(j["reason"], "duration") << j;
  EXPECT_GT(json_number(j, "telemetry_write_errors"), 0.0) << j;
  EXPECT_EQ(json_number(j, "csv_rows_dropped"), 0.0) << j;
  EXPECT_NE(err.find("tether-fw: error: --csv '/dev/full': "), std::string::npos) << err;
  ::unlink(json.c_str());
}

TEST(FwApp, StopRequestEndsARealTimeRunWithItsSummary) {
  const std::string bus = "mem:fwapp-rt";
  const std::string json = "/tmp/tether_fw_app_rt_" + std::to_string(::getpid()) + ".json";
  MiniPlant plant(bus, deg_to_rad(-82.82), false, 100.0);
  const FwOptions o = real_time_hold(bus, json);
  EXPECT_EQ(run_fw_stop_requested_after(o, 600), 0);
  const Json j = summary(json);
  EXPECT_EQ(j["reason"], "signal") << j;
  EXPECT_GT(json_number(j, "cycles"), 20.0);
  EXPECT_EQ(j["final_mode"], "hold") << j;
  EXPECT_TRUE(j.contains("wake_latency_us")) << j;
  // Late wake-ups (>= 1 period, 10 ms here): counted, the first of them timed, each >= a period.
  ASSERT_TRUE(j.contains("late_wakeups") && j.contains("late_wakeups_first")) << j;
  const auto late = j["late_wakeups"].get<uint64_t>();
  EXPECT_LE(late, j["cycles"].get<uint64_t>()) << j;
  EXPECT_EQ(j["late_wakeups_first"].size(), std::min<uint64_t>(late, 64)) << j;
  for (const auto& w : j["late_wakeups_first"]) EXPECT_GE(w["late_us"].get<double>(), 10000.0) << j;
  // Their times are from the loop's start on CLOCK_MONOTONIC (set beside a stall detector's):
  // a start in the run's past.
  ASSERT_TRUE(j.contains("loop_start_mono_ns")) << j;
  const int64_t now_ns = monotonic_ns();
  const auto start_ns = j["loop_start_mono_ns"].get<int64_t>();
  EXPECT_GT(start_ns, 0) << j;
  EXPECT_LT(start_ns, now_ns - 500'000'000) << "the run took 600 ms";
  ::unlink(json.c_str());
}

TEST(FwApp, ARealTimeRunWithASpinReportsItsSpinsInTheSummary) {
  const std::string bus = "mem:fwapp-spin";
  const std::string json = "/tmp/tether_fw_app_spin_" + std::to_string(::getpid()) + ".json";
  MiniPlant plant(bus, deg_to_rad(-82.82), false, 100.0);
  FwOptions o = real_time_hold(bus, json);
  o.spin_ns = 2'000'000;  // poll the last 2 ms of each period
  EXPECT_EQ(run_fw_stop_requested_after(o, 400), 0);
  const Json j = summary(json);
  EXPECT_EQ(json_number(j, "spin_us"), 2000.0) << j;
  const double early = json_number(j, "spins_early"), late = json_number(j, "spins_late");
  // One spin (or a sleep that ended too late to spin) per wake-up of the loop.
  EXPECT_GE(early + late, json_number(j, "cycles")) << j;
  EXPECT_LE(early + late, json_number(j, "cycles") + 1.0) << j;
  if (early > 0) {
    EXPECT_GT(json_number(j, "spin_cpu_ms"), 0.0) << j;
  }
  // Per early spin at most its 2 ms span plus that wake-up's latency (the poll's last read).
  const double wake_max_ms = j["wake_latency_us"]["max"].get<double>() / 1e3;
  EXPECT_LE(json_number(j, "spin_cpu_ms"), early * (2.0 + wake_max_ms + 1e-4) + 1e-3) << j;  // + rounding
  ASSERT_TRUE(j.contains("sleep_latency_us")) << j;
  ::unlink(json.c_str());
}

TEST(PlantClock, TheLeastDelayedSampleFixesThePlantsClock) {
  // x1800, the plant's wall0 at 1000 s: sample k (10 s apart) published at wall0 + t_k / 1800
  // plus a delay; one sample published 8 s (simulation) late does not move the clock back.
  const double s = 1800.0, wall0 = 1000.0;
  PlantClock c(s);
  EXPECT_FALSE(c.known());
  const double delays_s[] = {0.3, 0.1, 8.0, 0.2, 0.5};  // simulation seconds late
  for (int k = 0; k < 5; ++k) c.sample(10.0 * k, wall0 + (10.0 * k + delays_s[k]) / s);
  ASSERT_TRUE(c.known());
  EXPECT_DOUBLE_EQ(c.newest_time_s(), 40.0);
  // 8.2 s of simulation after sample 4's instant the plant is at 48.2 s (to the least delay, 0.1 s).
  EXPECT_NEAR(c.now_s(wall0 + 48.2 / s), 48.2 - 0.1, 1e-6);
  // A clock that went back is a new plant: its own samples only.
  c.sample(0.0, wall0 + 100.0 + 0.4 / s);
  EXPECT_NEAR(c.now_s(wall0 + 100.0 + 5.0 / s), 5.0 - 0.4, 1e-6);
  // Never before the newest sample; bad input is ignored.
  EXPECT_DOUBLE_EQ(c.now_s(0.0), 0.0);
  c.sample(std::nan(""), wall0);
  EXPECT_DOUBLE_EQ(c.newest_time_s(), 0.0);
  // The window forgets: after kWindow later samples the early least offset is gone.
  PlantClock w(s);
  w.sample(0.0, wall0);  // no delay
  for (int k = 1; k <= PlantClock::kWindow; ++k) w.sample(10.0 * k, wall0 + (10.0 * k + 2.0) / s);
  const double t_new = 10.0 * PlantClock::kWindow;
  EXPECT_NEAR(w.now_s(wall0 + (t_new + 5.0) / s), t_new + 3.0, 1e-6);
}

TEST(FwApp, UnopenableBusOrFilesAreOneLineErrorsWithExitOne) {
  std::atomic<bool> stop{false};
  FwOptions o;
  o.bus = "unix:../nope";
  o.log_level = "off";
  EXPECT_EQ(run_fw(o, stop), 1);
  o.bus = "mem:fwapp-files";
  o.csv = "/nonexistent-dir/x.csv";
  EXPECT_EQ(run_fw(o, stop), 1);
  o.csv.clear();
  o.json_summary = "/nonexistent-dir/x.json";
  EXPECT_EQ(run_fw(o, stop), 1);
}

}  // namespace
}  // namespace tether::fw
