// The lockstep protocol end to end without sockets: a PlantNode (lockstep) and the controller's
// side as tether-fw wires it (FwNode, Controller, LockstepDriver, following the driver's
// calling contract) on a simulated wall clock, joined by two links that can drop, delay and
// reorder single frames. The rig must follow lost, late and rejected samples back into step
// with a counted resynchronisation, never hang (the wall time of a run is bounded), and give
// the same plant rows as a clean run whenever no frame was lost.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <memory>
#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <random>
#include <vector>

#include "common/physics.hpp"
#include "firmware/controller.hpp"
#include "firmware/fw_node.hpp"
#include "firmware/lockstep.hpp"
#include "plant/plant_node.hpp"

namespace tether::fw {
namespace {

constexpr int64_t kRigMs = 1'000'000;
constexpr int64_t kUs = 1'000;
constexpr double kPeriodS = 10.0;  // the campaign's lockstep period

// A one-way link: every frame gets a delivery time (or is dropped) from the rule.
struct Link {
  // Returns the delay of the frame (nullopt: drop it). sim_s: the sender's simulation time.
  using Rule = std::function<std::optional<int64_t>(const ::can_frame&, int64_t now_ns, double sim_s)>;
  struct InFlight {
    int64_t at_ns;
    uint64_t seq;
    ::can_frame f;
  };
  Rule rule;
  std::vector<InFlight> q;
  uint64_t seq = 0;
  uint64_t dropped = 0;

  void send(const ::can_frame& f, int64_t now_ns, double sim_s) {
    const std::optional<int64_t> d = rule ? rule(f, now_ns, sim_s) : std::optional<int64_t>(0);
    if (!d) {
      ++dropped;
      return;
    }
    q.push_back({now_ns + *d, seq++, f});
  }
  int64_t next_ns() const {
    int64_t t = INT64_MAX;
    for (const InFlight& i : q) t = std::min(t, i.at_ns);
    return t;
  }
  // Delivers every frame due at now_ns, earliest first (ties in sending order: seq makes the order
  // total, so std::sort suffices; std::stable_sort's temporary buffer trips a clang + libstdc++ 12
  // ASan alloc-dealloc-mismatch report).
  template <class F>
  bool deliver(int64_t now_ns, F&& on) {
    std::sort(q.begin(), q.end(), [](const InFlight& a, const InFlight& b) {
      return a.at_ns != b.at_ns ? a.at_ns < b.at_ns : a.seq < b.seq;
    });
    std::size_t n = 0;
    while (n < q.size() && q[n].at_ns <= now_ns) on(q[n++].f);
    q.erase(q.begin(), q.begin() + static_cast<std::ptrdiff_t>(n));
    return n > 0;
  }
};

bool is_sensor(const ::can_frame& f) { return (f.can_id & CAN_SFF_MASK) >= 0x110 && (f.can_id & CAN_SFF_MASK) <= 0x113; }

Params rig_params() {
  Params p;
  p.controller.period_s = kPeriodS;
  p.sensor.period_s = kPeriodS;
  p.plant.step_s = kPeriodS;
  p.controller.target_deg = -14.08;
  p.controller.wn_rad_s = 1.7e-4;
  p.controller.zeta = 1.0;
  return p;
}

struct RigResult {
  bool finished = false;         // the plant reached the duration
  int64_t wall_ns = 0;           // simulated wall time used
  std::vector<plant::TelemetryRow> rows;
  plant::NodeCounters plant{};
  uint64_t step_resends = 0, steps_without_sample = 0, step_resyncs = 0;
  uint64_t fw_sequence_rejected = 0;
  uint64_t reports_checked = 0, report_mismatches = 0;  // the controller's actuator check
  Mode final_mode = Mode::Boot;
};

// One lockstep run of duration_s simulation seconds; gives up after wall_limit_ns of simulated
// wall time (a hang). exec_ns: the controller's time per iteration (what the loop costs).
// Sensor frames sent while the plant is in [dup_from_s, dup_to_s] are sent twice; from
// nan_from_s to nan_to_s the plant's sensor reads NaN (fault kind 5: no valid sample).
RigResult run_rig(double duration_s, Link::Rule to_fw, Link::Rule to_plant = {},
                  int64_t wall_limit_ns = 120'000 * kRigMs, int64_t exec_ns = 20 * kUs,
                  double dup_from_s = -1.0, double dup_to_s = -2.0, double nan_from_s = -1.0,
                  double nan_to_s = -2.0) {
  const Params p = rig_params();
  plant::NodeConfig pc;
  pc.lockstep = true;
  pc.from_rad = deg_to_rad(-82.82);
  pc.duration_s = duration_s;
  plant::PlantNode plant(p, pc);
  FwNode node(NodeConfig{}, 0);
  Controller ctl(model_physics(p), SafetyParams{}, ModeRequest::Maneuver);
  LockstepConfig lc;
  lc.dt_s = kPeriodS;
  lc.resend_after_ns = 100 * kRigMs;
  lc.duration_s = duration_s;
  LockstepDriver d(lc, 0);
  Link up, down;  // up: plant -> fw, down: fw -> plant
  up.rule = std::move(to_fw);
  down.rule = std::move(to_plant);
  RigResult res;

  int64_t now = 0;
  auto plant_out = [&] {
    const double sim = plant.sim_time_s();
    for (const ::can_frame& f : plant.outbox()) {
      up.send(f, now, sim);
      if (is_sensor(f) && sim >= dup_from_s && sim <= dup_to_s) up.send(f, now, sim);
    }
    plant.outbox().clear();
    for (const plant::TelemetryRow& r : plant.rows()) res.rows.push_back(r);
    plant.rows().clear();
  };
  auto fw_out = [&] {
    for (const ::can_frame& f : node.outbox()) down.send(f, now, plant.sim_time_s());
    node.clear_outbox();
  };
  auto plant_side = [&] {
    down.deliver(now, [&](const ::can_frame& f) { plant.on_frame(f, now); });
    const bool nan = plant.sim_time_s() >= nan_from_s && plant.sim_time_s() < nan_to_s;
    if (nan != (plant.plant().sensor_fault().kind == plant::SensorFault::NotANumber))
      plant.apply_fault(can::FaultInject{nan, static_cast<uint8_t>(can::FaultKind::SensorNaN), 0.0});
    plant.tick(now);
    plant_out();
  };
  plant_side();
  bool stopped = false;
  while (!stopped && now < wall_limit_ns) {
    // Receive: wait for the first frame at most what the driver allows (the plant answers
    // meanwhile), as tether-fw does.
    const int64_t until = now + d.wait_ns(now, lockstep_evidence(node, d));
    bool got = false;
    while (!got && now < until) {
      plant_side();
      got = up.deliver(now, [&](const ::can_frame& f) { node.on_frame(f, now); });
      if (got) break;
      const int64_t next = std::min({until, up.next_ns(), down.next_ns(), plant.next_deadline_ns()});
      now = std::max(now + 1, next);
    }
    now += exec_ns;
    Mode cycle_mode = Mode::Boot;
    const LockstepIteration it = lockstep_iteration(
        d, now, lockstep_evidence(node, d),
        [&] {
          node.send_sim_step(d.step_index(), kPeriodS);
          fw_out();
        },
        [&] {
          const ControllerOutput out = ctl.step(node.take_input(now), 0.0);
          node.send_setpoint(out, 0);
          fw_out();
        },
        [&](LockstepCycle& c) {
          const SensedInput in = node.take_input(now);
          const ControllerOutput out = ctl.step(in, kPeriodS);
          node.send_setpoint(out, static_cast<uint16_t>(in.sample_counter));
          now += exec_ns;
          c = LockstepCycle{now, in.has_sample && out.sample_time_plausible, in.sample_time_s};
          cycle_mode = out.mode;
          return true;
        });
    if (it == LockstepIteration::Stopped) {
      fw_out();
      stopped = true;
      break;
    }
    if (it == LockstepIteration::Stepped) res.final_mode = cycle_mode;
  }
  // Let the last frames arrive.
  for (int i = 0; i < 100; ++i) {
    now += kRigMs;
    plant_side();
  }
  res.finished = plant.finished();
  res.wall_ns = now;
  res.plant = plant.counters();
  res.step_resends = d.step_resends();
  res.steps_without_sample = d.steps_without_sample();
  res.step_resyncs = d.step_resyncs();
  res.reports_checked = ctl.counters().actuator_reports;
  res.report_mismatches = ctl.counters().actuator_mismatches;
  const NodeCounters& nc = node.counters();
  res.fw_sequence_rejected = nc.sensor.by_status[static_cast<std::size_t>(can::DecodeStatus::Repeated)] +
                             nc.sensor.by_status[static_cast<std::size_t>(can::DecodeStatus::WrongSequence)];
  return res;
}

// Rows compared field by field (the bits of the state and the applied resistance).
void expect_same_rows(const std::vector<plant::TelemetryRow>& a, const std::vector<plant::TelemetryRow>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].sample, b[i].sample) << i;
    ASSERT_EQ(a[i].t_s, b[i].t_s) << i;
    ASSERT_EQ(a[i].theta_rad, b[i].theta_rad) << i;
    ASSERT_EQ(a[i].rate_rad_s, b[i].rate_rad_s) << i;
    ASSERT_EQ(a[i].res_applied_ohm, b[i].res_applied_ohm) << i;
  }
}

constexpr double kDuration = 20000.0;    // 2,000 steps
constexpr double kFaultFromS = 10000.0, kFaultToS = 10600.0;  // the campaign's fault window (sim s)

TEST(LockstepRig, ACleanRunReachesTheDurationWithoutResendsOrResyncs) {
  const RigResult r = run_rig(kDuration, {});
  ASSERT_TRUE(r.finished);
  EXPECT_EQ(r.plant.steps, 2000u);
  EXPECT_EQ(r.step_resends, 0u);
  EXPECT_EQ(r.plant.steps_ignored, 0u);
  EXPECT_EQ(r.steps_without_sample, 0u);
}

// Late but complete samples (every sensor frame 3 ms late, inside the no-sample grace) change
// the wall time of the run, not its simulation: the plant rows are the clean run's bit for bit.
TEST(LockstepRig, LateSamplesWithinTheGraceGiveTheCleanRunsRowsBitForBit) {
  const RigResult clean = run_rig(kDuration, {});
  const RigResult late = run_rig(kDuration, [](const ::can_frame& f, int64_t, double) -> std::optional<int64_t> {
    return is_sensor(f) ? 3 * kRigMs : 0;
  });
  ASSERT_TRUE(clean.finished && late.finished);
  EXPECT_GT(late.wall_ns, clean.wall_ns);
  expect_same_rows(clean.rows, late.rows);
}

// The campaign's delay-sensor-20ms row (20 ms +- 5 ms per sensor frame, so frames of
// consecutive samples and re-publications overtake each other), with the controller loaded
// (the loop's own time per iteration from 20 us up to 3 ms).
TEST(LockstepRig, DelayedAndReorderedSensorFramesNeverHangTheRig) {
  int resynced = 0;
  for (uint32_t seed = 1; seed <= 40; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int64_t> jitter(-5 * kRigMs, 5 * kRigMs);
    auto rule = [&](const ::can_frame& f, int64_t, double sim_s) -> std::optional<int64_t> {
      if (!is_sensor(f) || sim_s < kFaultFromS || sim_s > kFaultToS) return 0;
      return 20 * kRigMs + jitter(rng);
    };
    const int64_t exec = (seed % 4 == 0 ? 3000 : seed % 4 == 1 ? 20 : seed % 4 == 2 ? 500 : 1500) * kUs;
    const RigResult r = run_rig(kDuration, rule, {}, 600'000 * kRigMs, exec);
    ASSERT_TRUE(r.finished) << "seed " << seed << ": hung at plant sample " << r.rows.back().sample
                            << ", steps_ignored " << r.plant.steps_ignored << ", resends " << r.step_resends;
    EXPECT_EQ(r.plant.steps, 2000u) << seed;
    resynced += r.step_resyncs > 0 ? 1 : 0;
  }
  EXPECT_GT(resynced, 0) << "no seed needed a resync: the case this test is for did not occur";
}

// The sensor frames of the sample at sim_s (every copy: first publication and re-publications)
// get `delay_ns`; `copies` limits it to the first n copies of each frame (0: all).
Link::Rule hit_sample(double sample_s, std::optional<int64_t> delay_ns, int copies = 0) {
  auto seen = std::make_shared<std::array<int, 4>>();
  return [=](const ::can_frame& f, int64_t, double sim_s) -> std::optional<int64_t> {
    if (!is_sensor(f) || std::abs(sim_s - sample_s) > 1e-6) return 0;
    int& n = (*seen)[(f.can_id & CAN_SFF_MASK) - 0x110];
    if (copies > 0 && ++n > copies) return 0;
    return delay_ns;
  };
}

TEST(LockstepRig, ALostSampleIsRepublishedAndTheRowsAreTheCleanRunsBitForBit) {
  const RigResult clean = run_rig(kDuration, {});
  const RigResult r = run_rig(kDuration, hit_sample(kFaultFromS, std::nullopt, 1));
  ASSERT_TRUE(r.finished);
  EXPECT_GE(r.step_resends, 1u) << "the re-publication was asked for";
  EXPECT_EQ(r.steps_without_sample, 0u);
  EXPECT_EQ(r.step_resyncs, 0u);
  expect_same_rows(clean.rows, r.rows);
}

// Every copy of one sample is held past three no-sample graces: the controller steps on
// without it and the rig runs ahead, then the held copies arrive tens to hundreds of steps
// late. Where E2E lets such a stale sample through (its alive counters happen to fit), the
// controller takes it and its step index goes back, and the plant ignores that SimStep: the rig
// must resynchronise (counted) and finish, not re-send forever.
TEST(LockstepRig, ASampleLateBeyondTheGraceEndsInACountedResyncNotAHang) {
  int resynced = 0;
  for (int64_t hold_ms = 31; hold_ms <= 60; ++hold_ms) {
    const RigResult r = run_rig(kDuration, hit_sample(kFaultFromS, hold_ms * kRigMs), {}, 60'000 * kRigMs);
    ASSERT_TRUE(r.finished) << hold_ms << " ms: hung, steps_ignored " << r.plant.steps_ignored;
    EXPECT_EQ(r.plant.steps, 2000u) << hold_ms;
    EXPECT_GE(r.steps_without_sample, 1u) << hold_ms << " ms: stepped on without the held sample";
    EXPECT_LT(r.wall_ns, 5'000 * kRigMs) << hold_ms;
    if (r.plant.steps_ignored > 0) {
      EXPECT_GE(r.step_resyncs, 1u) << hold_ms;
      ++resynced;
    }
  }
  EXPECT_GT(resynced, 0) << "no held sample moved the step back: the case did not occur";
}

// Sensor frames delivered twice for 100 s of simulation (each second copy Repeated to E2E):
// rejected and counted, the rig goes on in step.
TEST(LockstepRig, RepeatedSensorFramesAreRejectedAndTheRigGoesOn) {
  const RigResult r = run_rig(kDuration, {}, {}, 60'000 * kRigMs, 20 * kUs, kFaultFromS, kFaultFromS + 100.0);
  ASSERT_TRUE(r.finished);
  EXPECT_EQ(r.plant.steps, 2000u);
  EXPECT_GE(r.fw_sequence_rejected, 30u) << "the second copies were rejected";
  EXPECT_EQ(r.step_resyncs, 0u);
  EXPECT_EQ(r.plant.steps_ignored, 0u);
}

// Invalid readings (sensor NaN) for 600 s: the rig steps on without samples, so the newest
// valid sample the controller holds falls behind its step index; every plant frame is then
// lost for 350 ms (three step timeouts). The rig must not resynchronise back to that old
// sample (the plant would ignore every SimStep): it carries on and finishes.
TEST(LockstepRig, AfterInvalidReadingsAndATimeoutTheStepNeverGoesBackToAnOldSample) {
  int64_t cut_from = -1;
  Link::Rule rule = [&cut_from](const ::can_frame&, int64_t now, double sim_s) -> std::optional<int64_t> {
    if (cut_from < 0 && sim_s >= kFaultFromS + 300.0) cut_from = now;
    if (cut_from >= 0 && now >= cut_from && now < cut_from + 350 * kRigMs) return std::nullopt;
    return 0;
  };
  const RigResult r = run_rig(kDuration, rule, {}, 60'000 * kRigMs, 20 * kUs, -1.0, -2.0, kFaultFromS, kFaultToS);
  ASSERT_TRUE(r.finished) << "hung: steps_ignored " << r.plant.steps_ignored << ", resends " << r.step_resends
                          << ", resyncs " << r.step_resyncs;
  EXPECT_EQ(r.plant.steps, 2000u);
  EXPECT_GE(r.steps_without_sample, 50u) << "stepped on through the invalid readings";
  EXPECT_GE(r.step_resends, 3u) << "the cut cost step timeouts";
  EXPECT_EQ(r.plant.steps_ignored, 0u);
  EXPECT_EQ(r.step_resyncs, 0u);
}

// A stalled link (a gateway or the plant descheduled on a loaded host): the first `split` frames
// of the sample at sample_s arrive at once, everything the plant sends after them for stall_ns
// (the rest of the sample, its answers to re-publication requests) arrives when the stall ends.
Link::Rule stall_after(double sample_s, int split, int64_t stall_ns) {
  struct State {
    int seen = 0;
    int64_t from_ns = -1;
  };
  auto st = std::make_shared<State>();
  return [=](const ::can_frame&, int64_t now, double sim_s) -> std::optional<int64_t> {
    if (st->from_ns < 0) {
      if (std::abs(sim_s - sample_s) > 1e-6) return 0;
      if (st->seen++ < split) return 0;
      st->from_ns = now;
    }
    if (now < st->from_ns + stall_ns) return st->from_ns + stall_ns - now;
    return 0;
  };
}

// However long the stall and wherever it splits the sample (between telemetry and sensor
// frames, between sensor frames), the controller never steps over the sample the plant did
// publish and takes the sample's actuator report in the same cycle: the plant rows are the
// clean run's bit for bit; only the wall time and the re-sends differ.
TEST(LockstepRig, AStalledLinkChangesTheWallTimeNeverTheRows) {
  const RigResult clean = run_rig(kDuration, {});
  ASSERT_TRUE(clean.finished);
  EXPECT_GE(clean.reports_checked, 1990u) << "about one report per sample (2,000 steps)";
  for (double at_s : {0.0, kPeriodS, 2 * kPeriodS, kFaultFromS}) {  // the start-up's first cycles too
    for (int split = 1; split <= 5; ++split) {
      for (int64_t stall_ms : {15, 40, 120, 450}) {
        const RigResult r = run_rig(kDuration, stall_after(at_s, split, stall_ms * kRigMs));
        SCOPED_TRACE(::testing::Message() << "sample at " << at_s << " s, split after " << split
                                          << " frames, stall " << stall_ms << " ms");
        ASSERT_TRUE(r.finished);
        EXPECT_EQ(r.steps_without_sample, 0u);
        EXPECT_EQ(r.reports_checked, clean.reports_checked) << "each sample's report in its own cycle";
        EXPECT_EQ(r.report_mismatches, 0u);
        EXPECT_GT(r.wall_ns, clean.wall_ns);
        expect_same_rows(clean.rows, r.rows);
        if (::testing::Test::HasFailure()) return;
      }
    }
  }
}

}  // namespace
}  // namespace tether::fw
