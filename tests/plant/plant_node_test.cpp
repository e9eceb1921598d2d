#include "plant/plant_node.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <vector>

#include "can/bus/bus.hpp"
#include "common/config_digest.hpp"
#include "common/control.hpp"

namespace tether::plant {
namespace {

namespace cc = tether::can;
constexpr int64_t kMs = 1'000'000;
constexpr int64_t kS = 1'000'000'000;

// The controller's side of the wire: decodes what the plant sends with the codec.
struct Listener {
  cc::E2EReceiverState angle, rate, time, el, act, thermal, hb, digest;
  std::vector<cc::SensorAngle> angles;
  std::vector<cc::SensorRate> rates;
  std::vector<cc::SensorTime> times;
  std::vector<cc::PlantElectrical> electrical;
  std::vector<cc::PlantActuator> actuator;
  std::vector<cc::PlantThermal> thermals;
  std::vector<cc::Heartbeat> heartbeats;
  std::vector<cc::ConfigDigest> digests;
  std::vector<cc::DecodeStatus> angle_rejections;
  void take(std::vector<::can_frame>& box) {
    for (const auto& f : box) feed(f);
    box.clear();
  }
  void feed(const ::can_frame& f) {
    switch (f.can_id) {
      case 0x110: {
        cc::SensorAngle m;
        const auto st = cc::decode(f, angle, m);
        if (cc::accepted(st)) angles.push_back(m); else angle_rejections.push_back(st);
        break;
      }
      case 0x111: { cc::SensorRate m; if (cc::accepted(cc::decode(f, rate, m))) rates.push_back(m); break; }
      case 0x112: { cc::SensorTime m; if (cc::accepted(cc::decode(f, time, m))) times.push_back(m); break; }
      case 0x400: { cc::PlantElectrical m; if (cc::accepted(cc::decode(f, el, m))) electrical.push_back(m); break; }
      case 0x401: { cc::PlantActuator m; if (cc::accepted(cc::decode(f, act, m))) actuator.push_back(m); break; }
      case 0x404: { cc::PlantThermal m; if (cc::accepted(cc::decode(f, thermal, m))) thermals.push_back(m); break; }
      case 0x720: { cc::Heartbeat m; if (cc::accepted(cc::decode(f, hb, m))) heartbeats.push_back(m); break; }
      case 0x500: { cc::ConfigDigest m; if (cc::accepted(cc::decode(f, digest, m))) digests.push_back(m); break; }
      default: ADD_FAILURE() << "unexpected frame id " << std::hex << f.can_id;
    }
  }
};

// The controller's sending side.
struct Sender {
  cc::E2ESenderState sp, step, fault;
  ::can_frame setpoint(double ohm, bool open = false) {
    ::can_frame f{};
    cc::ResistorSetpoint m;
    m.open_circuit = open;
    m.res_u_ohm = ohm;
    EXPECT_EQ(cc::encode(m, sp, f), cc::EncodeStatus::Ok);
    return f;
  }
  ::can_frame sim_step(uint32_t k, double dt) {
    ::can_frame f{};
    cc::SimStep m;
    m.step_index = k;
    m.dt_s = dt;
    EXPECT_EQ(cc::encode(m, step, f), cc::EncodeStatus::Ok);
    return f;
  }
  ::can_frame fault_frame(bool enable, uint8_t kind, double value) {
    ::can_frame f{};
    cc::FaultInject m;
    m.enable = enable;
    m.fault_kind = kind;
    m.value = value;
    EXPECT_EQ(cc::encode(m, fault, f), cc::EncodeStatus::Ok);
    return f;
  }
};

NodeConfig lockstep_cfg(double from_deg = -82.82) {
  NodeConfig c;
  c.lockstep = true;
  c.from_rad = deg_to_rad(from_deg);
  return c;
}

TEST(PlantNode, StartPublishesBootHeartbeatAndSampleZero) {
  PlantNode n(Params{}, lockstep_cfg());
  Listener l;
  n.tick(5 * kS);
  l.take(n.outbox());
  ASSERT_EQ(l.heartbeats.size(), 1u);
  EXPECT_EQ(l.heartbeats[0].state, cc::NodeState::BootUp);
  ASSERT_EQ(l.angles.size(), 1u);
  EXPECT_EQ(l.angles[0].sample_counter, 0u);
  EXPECT_NEAR(l.angles[0].theta_rad, deg_to_rad(-82.82), 1e-7);
  ASSERT_EQ(l.times.size(), 1u);
  EXPECT_EQ(l.times[0].sim_time_s, 0.0);
  ASSERT_EQ(l.actuator.size(), 1u);
  // initial resistor: the equilibrium resistance of --from (~101 Ohm at -82.82 deg)
  EXPECT_NEAR(l.actuator[0].res_applied_ohm, 101.1, 1.0);
  EXPECT_EQ(n.rows().size(), 1u);
  // PlantThermal with the effects off: the initial temperatures and the fixed Res_i.
  ASSERT_EQ(l.thermals.size(), 1u);
  EXPECT_EQ(l.thermals[0].sample_counter, 0u);
  EXPECT_EQ(l.thermals[0].tether_K, 293.0);
  EXPECT_NEAR(l.thermals[0].res_i_ohm, 43.6085, 0.025);
  EXPECT_EQ(l.thermals[0].bank_K, 294.0);
  EXPECT_FALSE(l.thermals[0].bank_derated);
}

TEST(PlantNode, EveryHeartbeatIsFollowedByTheFullConfigurationDigestOfItsOwnValues) {
  Params p;
  p.actuator.res_u_max_ohm = 5000.0;
  PlantNode n(p, lockstep_cfg());
  Listener l;
  n.tick(0);
  l.take(n.outbox());
  ASSERT_EQ(l.digests.size(), kSharedValues.size()) << "one frame per shared value at start";
  const SharedConfig mine{p, true};
  for (std::size_t i = 0; i < kSharedValues.size(); ++i) {
    EXPECT_EQ(l.digests[i].item_index, i);
    EXPECT_EQ(l.digests[i].item_count, kSharedValues.size());
    EXPECT_EQ(l.digests[i].item_hash, shared_value_hash(i, mine)) << kSharedValues[i].name;
  }
  EXPECT_NE(l.digests[0].item_hash, shared_value_hash(0, SharedConfig{Params{}, true}))
      << "res_u_max_ohm differs from the default";
  n.tick(1 * kS);
  l.take(n.outbox());
  EXPECT_EQ(l.heartbeats.size(), 2u);
  EXPECT_EQ(l.digests.size(), 2 * kSharedValues.size()) << "again with the next heartbeat";
  EXPECT_EQ(n.counters().config_digests, 2u);
}

TEST(PlantNode, AControllerBootUpHeartbeatIsAnsweredWithTheDigestOncePerBootUp) {
  PlantNode n(Params{}, lockstep_cfg());
  Listener l;
  n.tick(0);
  l.take(n.outbox());
  const std::size_t at_start = l.digests.size();
  cc::E2ESenderState hb_tx;
  auto hb = [&](cc::NodeState st, uint32_t up) {
    ::can_frame f{};
    EXPECT_EQ(cc::encode(cc::Heartbeat{cc::Node::Controller, st, up}, hb_tx, f), cc::EncodeStatus::Ok);
    return f;
  };
  n.on_frame(hb(cc::NodeState::BootUp, 0), 10 * kMs);
  l.take(n.outbox());
  EXPECT_EQ(l.digests.size(), at_start + kSharedValues.size()) << "answered at once";
  n.on_frame(hb(cc::NodeState::BootUp, 0), 20 * kMs);
  l.take(n.outbox());
  EXPECT_EQ(l.digests.size(), at_start + kSharedValues.size()) << "a repeated BootUp: not again";
  n.on_frame(hb(cc::NodeState::Operational, 0), 30 * kMs);
  n.on_frame(hb(cc::NodeState::BootUp, 0), 40 * kMs);  // restarted
  l.take(n.outbox());
  EXPECT_EQ(l.digests.size(), at_start + 2 * kSharedValues.size()) << "a restarted controller";
}

TEST(PlantNode, LockstepStepMatchesThePlantSteppedDirectly) {
  const Params p;
  PlantNode n(p, lockstep_cfg());
  Sender s;
  Listener l;
  n.tick(0);
  l.take(n.outbox());
  Plant ref(p, deg_to_rad(-82.82), ResistorInput{false, 101.0});
  for (uint32_t k = 0; k < 50; ++k) {
    const double r = 200.0 + 5.0 * k;
    n.on_frame(s.setpoint(r), k * kMs);
    n.on_frame(s.sim_step(k, 1.0), k * kMs);
    ref.command(ResistorInput{false, r});
    ref.step(1.0);
  }
  l.take(n.outbox());
  EXPECT_EQ(n.counters().steps, 50u);
  EXPECT_EQ(n.sample_index(), 50u);
  EXPECT_DOUBLE_EQ(n.sim_time_s(), 50.0);
  EXPECT_DOUBLE_EQ(n.plant().state().x.theta_rad, ref.state().x.theta_rad);
  ASSERT_EQ(l.angles.size(), 51u);
  EXPECT_EQ(l.angles.back().sample_counter, 50u);
  EXPECT_NEAR(l.angles.back().theta_rad, ref.state().x.theta_rad, 0.6e-7);
  EXPECT_NEAR(l.rates.back().rate_rad_s, ref.state().x.rate_rad_s, 0.6e-9);
  EXPECT_DOUBLE_EQ(l.times.back().sim_time_s, 50.0);
  EXPECT_NEAR(l.actuator.back().res_applied_ohm, 200.0 + 5.0 * 49, 0.01);
}

TEST(PlantNode, LockstepRepublishesOnPreviousIndexAndIgnoresOthers) {
  PlantNode n(Params{}, lockstep_cfg());
  Sender s;
  Listener l;
  n.tick(0);
  n.on_frame(s.sim_step(0, 1.0), 0);
  l.take(n.outbox());
  const double theta1 = n.plant().state().x.theta_rad;
  n.on_frame(s.sim_step(0, 1.0), 0);  // lost sample 1? re-publish it
  n.on_frame(s.sim_step(7, 1.0), 0);  // nonsense: ignored
  n.on_frame(s.sim_step(1, 0.0), 0);  // dt 0: refused
  l.take(n.outbox());
  EXPECT_EQ(n.counters().steps, 1u);
  EXPECT_EQ(n.counters().steps_republished, 1u);
  EXPECT_EQ(n.counters().steps_ignored, 1u);
  EXPECT_EQ(n.counters().steps_bad_dt, 1u);
  EXPECT_EQ(n.plant().state().x.theta_rad, theta1);
  ASSERT_EQ(l.angles.size(), 3u);  // sample 0, sample 1, sample 1 again
  EXPECT_EQ(l.angles[2].sample_counter, 1u);
}

TEST(PlantNode, LockstepRepublishesEvery200msOfWallTimeWhileWaiting) {
  PlantNode n(Params{}, lockstep_cfg());
  Listener l;
  n.tick(0);
  l.take(n.outbox());
  n.tick(150 * kMs);
  EXPECT_TRUE(n.outbox().empty());
  n.tick(201 * kMs);
  l.take(n.outbox());
  EXPECT_EQ(l.angles.size(), 2u);
  EXPECT_EQ(n.counters().republished, 1u);
  EXPECT_EQ(n.next_deadline_ns(), 401 * kMs);
  EXPECT_EQ(n.sim_time_s(), 0.0);  // waiting never advances simulation time
}

TEST(PlantNode, HeartbeatIsOncePerWallSecondWhateverTheSimulationDoes) {
  PlantNode n(Params{}, lockstep_cfg());
  Listener l;
  for (int64_t t = 0; t <= 3500 * kMs; t += 50 * kMs) n.tick(t);
  l.take(n.outbox());
  ASSERT_EQ(l.heartbeats.size(), 4u);  // boot + 1 s, 2 s, 3 s
  EXPECT_EQ(l.heartbeats[0].state, cc::NodeState::BootUp);
  EXPECT_EQ(l.heartbeats[3].state, cc::NodeState::Operational);
  EXPECT_EQ(l.heartbeats[3].uptime_s, 3u);
}

TEST(PlantNode, RealTimeFollowsTheScaledWallClock) {
  Params p;
  NodeConfig c;
  c.time_scale = 100.0;
  c.from_rad = -1.0;
  PlantNode n(p, c);
  Listener l;
  n.tick(0);
  for (int i = 1; i <= 200; ++i) n.tick(i * 10 * kMs);  // one sample period per tick
  l.take(n.outbox());
  EXPECT_DOUBLE_EQ(n.sim_time_s(), 200.0);
  EXPECT_EQ(n.sample_index(), 200u);
  EXPECT_EQ(n.counters().samples_skipped, 0u);
  ASSERT_EQ(l.times.size(), 201u);
  for (std::size_t k = 0; k < l.times.size(); ++k) {
    EXPECT_EQ(l.times[k].sample_counter, k);
    EXPECT_NEAR(l.times[k].sim_time_s, static_cast<double>(k), 1e-9);
  }
  // half a period later: no new sample yet
  n.tick(2005 * kMs);
  EXPECT_EQ(n.sample_index(), 200u);
}

TEST(PlantNode, RealTimeTrajectoryDoesNotDependOnTheTimeScale) {
  auto run = [](double scale) {
    NodeConfig c;
    c.time_scale = scale;
    c.from_rad = deg_to_rad(-82.82);
    PlantNode n(Params{}, c);
    Sender s;
    n.tick(0);
    const int64_t period_ns = static_cast<int64_t>(1e9 / scale);
    for (int k = 1; k <= 300; ++k) {
      if (k % 10 == 0) n.on_frame(s.setpoint(100.0 + k), k * period_ns);
      n.tick(k * period_ns + 1);
    }
    return n.rows();
  };
  const auto a = run(10.0), b = run(1000.0);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_DOUBLE_EQ(a[i].t_s, b[i].t_s);
    EXPECT_DOUBLE_EQ(a[i].theta_rad, b[i].theta_rad);
  }
}

TEST(PlantNode, FrozenRealTimePlantCatchesUpAndPublishesOnlyTheNewestSample) {
  NodeConfig c;
  c.time_scale = 10.0;
  c.from_rad = -1.0;
  PlantNode n(Params{}, c);
  Listener l;
  n.tick(0);
  l.take(n.outbox());
  n.tick(5 * kS);  // as after SIGSTOP ... SIGCONT: 50 simulation seconds at once
  l.take(n.outbox());
  EXPECT_EQ(n.sample_index(), 50u);
  EXPECT_EQ(n.counters().samples_skipped, 49u);
  EXPECT_EQ(n.rows().size(), 51u);  // every instant still has its truth row
  ASSERT_EQ(l.angles.size(), 2u);
  EXPECT_EQ(l.angles[1].sample_counter, 50u);
  // the physics went through every step: same state as 50 separate steps
  Plant ref(Params{}, -1.0, equilibrium_input(Physics(Params{}), -1.0));
  ref.step(50.0);
  EXPECT_DOUBLE_EQ(n.plant().state().x.theta_rad, ref.state().x.theta_rad);
}

TEST(PlantNode, RejectedFramesAreCountedByReasonAndNeverActedOn) {
  PlantNode n(Params{}, lockstep_cfg());
  Sender s;
  n.tick(0);
  ::can_frame bad_crc = s.setpoint(999.0);
  bad_crc.data[5] ^= 0x10;
  n.on_frame(bad_crc, 0);
  ::can_frame short_frame = s.setpoint(888.0);
  short_frame.len = 6;
  n.on_frame(short_frame, 0);
  ::can_frame ext = s.setpoint(777.0);
  ext.can_id |= CAN_EFF_FLAG;
  n.on_frame(ext, 0);
  ::can_frame unknown{};
  unknown.can_id = 0x555;
  unknown.len = 8;
  n.on_frame(unknown, 0);
  const auto& c = n.counters();
  const auto sp = static_cast<std::size_t>(cc::FrameId::ResistorSetpoint);
  EXPECT_EQ(c.rejected[sp][static_cast<std::size_t>(cc::DecodeStatus::WrongCrc)], 1u);
  EXPECT_EQ(c.rejected[sp][static_cast<std::size_t>(cc::DecodeStatus::WrongLength)], 1u);
  EXPECT_EQ(c.rejected_total, 2u);
  EXPECT_EQ(c.unknown_id, 2u);
  EXPECT_EQ(c.setpoints, 0u);
  EXPECT_FALSE(n.plant().actuator().have_setpoint);
  // a replayed (repeated) frame is rejected too
  const ::can_frame good = s.setpoint(500.0);
  n.on_frame(good, 0);
  n.on_frame(good, 0);
  EXPECT_EQ(c.setpoints, 1u);
  EXPECT_EQ(c.rejected[sp][static_cast<std::size_t>(cc::DecodeStatus::Repeated)], 1u);
  EXPECT_NEAR(n.plant().actuator().applied.res_u_ohm, 500.0, 1e-3);
}

TEST(PlantNode, SensorFaultFramesShapeWhatTheControllerReceives) {
  PlantNode n(Params{}, lockstep_cfg(-30.0));
  Sender s;
  Listener l;
  n.tick(0);
  l.take(n.outbox());
  uint32_t k = 0;
  auto step = [&] {
    n.on_frame(s.sim_step(k++, 1.0), 0);
    l.take(n.outbox());
  };
  n.on_frame(s.fault_frame(true, 7, 0), 0);  // dropout
  step();
  EXPECT_EQ(l.angles.size(), 1u);
  EXPECT_EQ(l.actuator.size(), 2u);  // telemetry continues
  n.on_frame(s.fault_frame(true, 5, 0), 0);  // NaN -> out-of-range raw on a valid frame
  step();
  ASSERT_EQ(l.angle_rejections.size(), 1u);
  EXPECT_EQ(l.angle_rejections[0], cc::DecodeStatus::OutOfRange);
  EXPECT_EQ(l.rates.size(), 2u);  // rate and time still valid
  n.on_frame(s.fault_frame(true, 6, 4.0), 0);  // 4 rad: out of range
  step();
  ASSERT_EQ(l.angle_rejections.size(), 2u);
  EXPECT_EQ(l.angle_rejections[1], cc::DecodeStatus::OutOfRange);
  n.on_frame(s.fault_frame(true, 1, -1.25), 0);  // stuck at -1.25 rad
  step();
  step();
  ASSERT_EQ(l.angles.size(), 3u);
  EXPECT_NEAR(l.angles[1].theta_rad, -1.25, 1e-7);
  EXPECT_NEAR(l.angles[2].theta_rad, -1.25, 1e-7);
  n.on_frame(s.fault_frame(true, 3, 0.1), 0);  // bias
  step();
  EXPECT_NEAR(l.angles.back().theta_rad, n.plant().state().x.theta_rad + 0.1, 1e-7);
  EXPECT_TRUE(l.electrical.back().fault_active);
  n.on_frame(s.fault_frame(false, 0, 0), 0);  // clear all
  step();
  EXPECT_NEAR(l.angles.back().theta_rad, n.plant().state().x.theta_rad, 1e-7);
  EXPECT_FALSE(l.electrical.back().fault_active);
  EXPECT_EQ(n.counters().faults_applied, 5u);
  EXPECT_EQ(n.counters().faults_cleared, 1u);
}

TEST(PlantNode, ActuatorFaultFramesAndInvalidFaultsAreHandled) {
  PlantNode n(Params{}, lockstep_cfg(-30.0));
  Sender s;
  Listener l;
  n.tick(0);
  n.on_frame(s.setpoint(300.0), 0);
  n.on_frame(s.fault_frame(true, 8, 1234.5), 0);
  n.on_frame(s.sim_step(0, 1.0), 0);
  l.take(n.outbox());
  EXPECT_NEAR(l.actuator.back().res_applied_ohm, 1234.5, 0.01);
  n.on_frame(s.fault_frame(true, 9, 0), 0);
  n.on_frame(s.sim_step(1, 1.0), 0);
  l.take(n.outbox());
  EXPECT_TRUE(l.electrical.back().open_circuit);
  EXPECT_EQ(l.electrical.back().current_A, 0.0);
  n.on_frame(s.fault_frame(false, 9, 0), 0);
  n.on_frame(s.sim_step(2, 1.0), 0);
  l.take(n.outbox());
  EXPECT_FALSE(l.electrical.back().open_circuit);
  EXPECT_NEAR(l.actuator.back().res_applied_ohm, 300.0, 0.01);
  n.on_frame(s.fault_frame(true, 200, 0), 0);      // unknown kind
  n.on_frame(s.fault_frame(true, 8, -5.0), 0);     // negative resistance
  n.on_frame(s.fault_frame(true, 1, 99.0), 0);     // stuck at an impossible angle
  n.on_frame(s.fault_frame(true, 0, 0), 0);        // "enable all" is meaningless
  EXPECT_EQ(n.counters().faults_rejected, 4u);
  EXPECT_EQ(n.plant().actuator_fault().kind, ActuatorFault::None);
  EXPECT_EQ(n.plant().sensor_fault().kind, SensorFault::None);
}

TEST(PlantNode, SetpointLossIsFlaggedInTelemetryAfterTheSimulationTimeout) {
  Params p;
  p.actuator.setpoint_timeout_s = 5.0;
  PlantNode n(p, lockstep_cfg(-30.0));
  Sender s;
  Listener l;
  n.tick(0);
  n.on_frame(s.setpoint(400.0), 0);
  for (uint32_t k = 0; k < 8; ++k) n.on_frame(s.sim_step(k, 1.0), 0);
  l.take(n.outbox());
  ASSERT_EQ(l.electrical.size(), 9u);
  EXPECT_FALSE(l.electrical[5].setpoint_lost);  // t = 5 s: exactly the timeout
  EXPECT_TRUE(l.electrical[6].setpoint_lost);
  EXPECT_NEAR(l.actuator[8].res_applied_ohm, 400.0, 0.01);  // still held
}

TEST(PlantNode, DurationEndsTheRunInBothModes) {
  NodeConfig c = lockstep_cfg();
  c.duration_s = 3.0;
  PlantNode n(Params{}, c);
  Sender s;
  n.tick(0);
  for (uint32_t k = 0; k < 5; ++k) n.on_frame(s.sim_step(k, 1.0), 0);
  EXPECT_TRUE(n.finished());
  EXPECT_EQ(n.counters().steps, 3u);
  EXPECT_EQ(n.counters().steps_after_end, 1u);  // step 3; step 4 is not the current index
  NodeConfig r;
  r.time_scale = 100.0;
  r.duration_s = 10.0;
  PlantNode m(Params{}, r);
  m.tick(0);
  m.tick(10 * kS);
  EXPECT_TRUE(m.finished());
  EXPECT_DOUBLE_EQ(m.sim_time_s(), 10.0);
}

TEST(PlantNode, ReceiveFiltersPassExactlyTheConsumedCatalogueFrames) {
  const std::vector<::can_filter> filters = receive_filters();
  ASSERT_EQ(filters.size(), kConsumedFrames.size());
  for (const cc::FrameSpec& spec : cc::kCatalogue) {
    bool passes = false;
    for (const ::can_filter& f : filters) passes = passes || cc::filter_matches(f, spec.can_id);
    EXPECT_EQ(passes, consumes(spec.key)) << spec.name;
  }
  EXPECT_TRUE(consumes(cc::FrameId::ResistorSetpoint));
  EXPECT_TRUE(consumes(cc::FrameId::HeartbeatController));
  EXPECT_FALSE(consumes(cc::FrameId::HeartbeatPlant));  // its own
  EXPECT_FALSE(consumes(cc::FrameId::SensorAngle));
}

TEST(PlantNode, EveryWireFaultKindMapsToOnePlantFaultAndBack) {
  for (const cc::FaultKindInfo& i : cc::kFaultKinds) {
    const SensorFault s = sensor_fault_of(i.kind);
    const ActuatorFault a = actuator_fault_of(i.kind);
    if (i.kind == FaultKind::All) {
      EXPECT_EQ(s, SensorFault::None);
      EXPECT_EQ(a, ActuatorFault::None);
      continue;
    }
    EXPECT_NE(s == SensorFault::None, a == ActuatorFault::None) << i.name;
    EXPECT_EQ(s != SensorFault::None ? fault_kind_of(s) : fault_kind_of(a), i.kind) << i.name;
  }
  EXPECT_FALSE(fault_kind_from_wire(11).has_value());
  EXPECT_FALSE(fault_kind_from_wire(255).has_value());
}

TEST(PlantNode, NotConsumedCatalogueFramesAreCountedAsNotForUs) {
  PlantNode n(Params{}, lockstep_cfg());
  n.tick(0);
  cc::E2ESenderState tx;
  ::can_frame f{};
  cc::Heartbeat hb;
  hb.node = cc::Node::Operator;
  ASSERT_EQ(cc::encode(hb, tx, f), cc::EncodeStatus::Ok);
  n.on_frame(f, 0);
  ::can_frame corrupt = f;
  corrupt.data[0] ^= 0xFF;  // not even decoded: the plant does not consume it
  n.on_frame(corrupt, 0);
  EXPECT_EQ(n.counters().not_for_us, 2u);
  EXPECT_EQ(n.counters().rejected_total, 0u);
}

// The controller's three status frames of one cycle.
struct ReportSender {
  cc::Sender tx;
  std::array<::can_frame, 3> frames(uint8_t cycle, cc::ControllerMode mode, double target_rad, uint32_t slips) {
    cc::ControllerReport r;
    r.cycle_counter = cycle;
    r.mode = mode;
    r.target_rad = target_rad;
    r.res_u_cmd_ohm = 321.0;
    r.cycle_slips = slips;
    r.worst_exec_us = 17;
    r.fault_flags = cc::kCtlFaultGuard;
    std::array<::can_frame, 3> out{};
    EXPECT_EQ(tx.encode(r, out), cc::EncodeStatus::Ok);
    return out;
  }
};

TEST(PlantNode, ControllerViewIsTheLastCompleteReport) {
  PlantNode n(Params{}, lockstep_cfg());
  n.tick(0);
  ReportSender rs;
  const auto a = rs.frames(1, cc::ControllerMode::Maneuver, -0.25, 3);
  n.on_frame(a[0], 0);
  n.on_frame(a[1], 0);
  EXPECT_FALSE(n.controller().have_status);  // two of three parts: not yet a report
  n.on_frame(a[2], 0);
  ASSERT_TRUE(n.controller().have_status);
  EXPECT_EQ(n.controller().mode, cc::ControllerMode::Maneuver);
  EXPECT_NEAR(n.controller().target_rad, -0.25, 1e-7);
  EXPECT_NEAR(n.controller().res_u_cmd_ohm, 321.0, 0.01);
  EXPECT_EQ(n.controller().cycle_slips, 3u);
  EXPECT_EQ(n.controller().worst_exec_us, 17u);
  EXPECT_EQ(n.controller().fault_flags, cc::kCtlFaultGuard);
  // a cycle whose Loop frame is lost leaves the view at the last complete report
  const auto b = rs.frames(2, cc::ControllerMode::Safe, -0.5, 4);
  n.on_frame(b[0], 0);
  n.on_frame(b[1], 0);
  const auto c = rs.frames(3, cc::ControllerMode::Safe, -0.5, 5);
  n.on_frame(c[0], 0);
  EXPECT_EQ(n.controller().mode, cc::ControllerMode::Maneuver);
  n.on_frame(c[1], 0);
  n.on_frame(c[2], 0);
  EXPECT_EQ(n.controller().mode, cc::ControllerMode::Safe);
  EXPECT_EQ(n.controller().cycle_slips, 5u);
}

TEST(PlantNode, ControllerRestartIsSeenThroughItsHeartbeat) {
  PlantNode n(Params{}, lockstep_cfg());
  n.tick(0);
  auto heartbeat = [](cc::E2ESenderState& tx, cc::NodeState st, uint32_t up) {
    cc::Heartbeat hb;
    hb.node = cc::Node::Controller;
    hb.state = st;
    hb.uptime_s = up;
    ::can_frame f{};
    EXPECT_EQ(cc::encode(hb, tx, f), cc::EncodeStatus::Ok);
    return f;
  };
  cc::E2ESenderState first;
  for (uint32_t up = 0; up < 5; ++up)
    n.on_frame(heartbeat(first, up == 0 ? cc::NodeState::BootUp : cc::NodeState::Operational, up), 0);
  EXPECT_EQ(n.controller().restarts_seen, 0u);
  cc::E2ESenderState restarted;  // its alive counter starts afresh
  n.on_frame(heartbeat(restarted, cc::NodeState::BootUp, 0), 0);
  EXPECT_EQ(n.controller().restarts_seen, 1u);
  EXPECT_EQ(n.controller().heartbeat_resyncs, 1u);
  EXPECT_EQ(n.controller().heartbeat_state, cc::NodeState::BootUp);
}

TEST(RunStats, SettleTimeIsTheLastSampleOutsideATenthOfADegreeOfTheControllersTarget) {
  RunStats st;
  ControllerView none;
  ControllerView ctl;
  ctl.have_status = true;
  ctl.target_rad = deg_to_rad(-14.08);
  auto row = [](double t, double theta_deg, bool open, double res) {
    TelemetryRow r{};
    r.t_s = t;
    r.theta_rad = deg_to_rad(theta_deg);
    r.open_circuit = open;
    r.res_applied_ohm = res;
    return r;
  };
  st.add(row(0, -14.08, false, 101.0), false, none);  // no target yet: counts as outside
  EXPECT_EQ(st.settle.settle_time_s(), 0.0);
  st.add(row(1, -14.08, false, 101.0), false, none);
  EXPECT_EQ(st.settle.settle_time_s(), 1.0);
  EXPECT_FALSE(st.have_target);
  EXPECT_FALSE(st.have_res);  // no setpoint yet
  st.add(row(2, -20.0, false, 300.0), true, ctl);
  st.add(row(3, -14.15, false, 500.0), true, ctl);  // 0.07 deg off: inside
  st.add(row(4, -14.0, true, 0.0), true, ctl);      // 0.08 deg off; open circuit: not in the range
  EXPECT_TRUE(st.have_target);
  EXPECT_DOUBLE_EQ(st.target_rad, deg_to_rad(-14.08));
  EXPECT_EQ(st.settle.settle_time_s(), 2.0);
  EXPECT_TRUE(st.have_res);
  EXPECT_EQ(st.min_res_applied_ohm, 300.0);
  EXPECT_EQ(st.max_res_applied_ohm, 500.0);
  // the same as the one settle-time definition
  SettleTracker ref;
  ref.add_without_target(1);
  ref.add(2, deg_to_rad(-20.0), deg_to_rad(-14.08));
  ref.add(3, deg_to_rad(-14.15), deg_to_rad(-14.08));
  ref.add(4, deg_to_rad(-14.0), deg_to_rad(-14.08));
  EXPECT_EQ(st.settle.settle_time_s(), ref.settle_time_s());
}

// End to end over the in-process bus: a minimal lockstep controller running Eq. 13 on what it
// receives, against the same loop run on the plant directly (no CAN). The difference is the
// frames' quantization only.
TEST(PlantNode, LockstepOverMemBusMatchesTheDirectLoopWithinFrameQuantization) {
  auto pa = cc::open_bus("mem:plant-node-test");
  auto ca = cc::open_bus("mem:plant-node-test");
  ASSERT_TRUE(pa.bus) << pa.error;
  ASSERT_TRUE(ca.bus) << ca.error;
  const Params p;
  const Physics ph(p);
  const auto gains = ControlGains::from(1.0, 1.7e-4);
  const double target = deg_to_rad(-14.08);
  PlantNode n(p, lockstep_cfg());
  Sender s;
  Listener l;
  auto pump_plant = [&] {
    cc::RxFrame rx;
    while (pa.bus->receive(rx, 0) == cc::BusStatus::Ok) n.on_frame(rx.frame, 0);
    for (const auto& f : n.outbox()) ASSERT_EQ(pa.bus->send(f), cc::BusStatus::Ok);
    n.outbox().clear();
  };
  auto pump_ctl = [&] {
    cc::RxFrame rx;
    while (ca.bus->receive(rx, 0) == cc::BusStatus::Ok) l.feed(rx.frame);
  };
  n.tick(0);
  pump_plant();
  Plant direct(p, deg_to_rad(-82.82), equilibrium_input(ph, deg_to_rad(-82.82)));
  const int steps = 3000;
  for (int k = 0; k < steps; ++k) {
    pump_ctl();
    ASSERT_FALSE(l.angles.empty());
    ASSERT_EQ(l.angles.back().sample_counter, static_cast<uint16_t>(k));
    const TetherState sensed{l.angles.back().theta_rad, l.rates.back().rate_rad_s};
    const ControlOutput u = control_law(ph, l.times.back().sim_time_s, sensed, target, gains);
    ASSERT_EQ(ca.bus->send(s.setpoint(u.command.res_u_ohm, u.command.open_circuit)), cc::BusStatus::Ok);
    ASSERT_EQ(ca.bus->send(s.sim_step(static_cast<uint32_t>(k), 1.0)), cc::BusStatus::Ok);
    pump_plant();
    const ControlOutput ud = control_law(ph, direct.state().t_s, direct.state().x, target, gains);
    direct.command(ud.command);
    direct.step(1.0);
  }
  pump_ctl();
  EXPECT_EQ(n.counters().steps, static_cast<uint64_t>(steps));
  EXPECT_EQ(n.counters().rejected_total, 0u);
  // the maneuver has started to move the tether ...
  EXPECT_GT(std::abs(direct.state().x.theta_rad - deg_to_rad(-82.82)), deg_to_rad(0.5));
  // ... and the CAN loop follows the direct loop to within a few angle quanta (1e-7 rad)
  EXPECT_NEAR(n.plant().state().x.theta_rad, direct.state().x.theta_rad, 1e-5);
}


// A real-time plant stopped (SIGSTOP) for `frozen` wall time while the controller's setpoints
// queued in its socket: the burst handed over on resume with each frame's arrival time is
// integrated piecewise, each setpoint from the plant step it arrived in, exactly as the plant
// that got them on time. Without arrival times (the old path) the whole gap runs on one setpoint.
struct FreezeRun {
  std::vector<TelemetryRow> rows;
  double theta_rad = 0, rate_rad_s = 0;
  uint64_t skipped = 0, samples_published = 0, caught_up = 0;
};
enum class Delivery { OnTime, QueuedWithArrivalTimes, QueuedWithoutArrivalTimes };
FreezeRun run_with_freeze(Delivery how, std::vector<double>& schedule) {
  const Params p;  // plant step and sensor period 1 s
  const Physics ph(p);
  NodeConfig c;
  c.time_scale = 1000.0;  // 1 simulation s per wall ms
  c.from_rad = deg_to_rad(-82.82);
  PlantNode n(p, c);
  Sender s;
  const auto gains = ControlGains::from(1.0, 1.7e-4);
  const double target = deg_to_rad(-14.08);
  const int64_t step_ns = kMs;                      // wall time of one plant step
  const int64_t freeze_from = 2000 * kMs, freeze_to = 5000 * kMs;  // 3000 simulation s stopped
  // The controller's setpoints: Eq. 13 every 10 s on the reference (on-time) trajectory,
  // arriving 0.3 s (simulation) after their sample; the same values in every delivery (the
  // on-time run records them).
  struct Queued { ::can_frame f; int64_t rx_ns; };
  std::vector<Queued> queue;
  FreezeRun out;
  n.tick(0);
  for (int64_t w = step_ns; w <= 8000 * kMs; w += step_ns) {
    const bool frozen = how != Delivery::OnTime && w > freeze_from && w <= freeze_to;
    if (!frozen) {
      if (!queue.empty()) {  // resume: the queued burst, handed over at once, then the clock
        for (const Queued& q : queue) {
          if (how == Delivery::QueuedWithArrivalTimes) n.on_frame(q.f, w, q.rx_ns);
          else n.on_frame(q.f, w);
        }
        queue.clear();
        EXPECT_EQ(n.outbox().size(), 0u) << "samples reached in the catch-up wait for the tick";
      }
      n.tick(w);
    }
    if (w % (10 * kMs) == 0) {  // sample instant of a control cycle: the setpoint 0.3 ms later
      const std::size_t i = static_cast<std::size_t>(w / (10 * kMs));
      if (how == Delivery::OnTime) {
        if (schedule.size() < i) schedule.resize(i);
        schedule[i - 1] = control_law(ph, n.sim_time_s(), n.plant().state().x, target, gains).command.res_u_ohm;
      }
      const ::can_frame f = s.setpoint(schedule.at(i - 1));
      const int64_t rx = w + 300'000;
      if (frozen) {
        queue.push_back({f, rx});
      } else {
        n.on_frame(f, rx, rx);
      }
    }
    n.outbox().clear();
  }
  out.rows = n.rows();
  out.theta_rad = n.plant().state().x.theta_rad;
  out.rate_rad_s = n.plant().state().x.rate_rad_s;
  out.skipped = n.counters().samples_skipped;
  out.samples_published = n.counters().samples_published;
  out.caught_up = n.counters().frames_caught_up;
  return out;
}

TEST(PlantNode, QueuedSetpointsWithArrivalTimesAreIntegratedPiecewiseAsIfOnTime) {
  std::vector<double> schedule;
  const FreezeRun on_time = run_with_freeze(Delivery::OnTime, schedule);
  const FreezeRun piecewise = run_with_freeze(Delivery::QueuedWithArrivalTimes, schedule);
  const FreezeRun held = run_with_freeze(Delivery::QueuedWithoutArrivalTimes, schedule);
  ASSERT_EQ(on_time.rows.size(), 8001u);
  ASSERT_EQ(piecewise.rows.size(), on_time.rows.size());
  ASSERT_EQ(held.rows.size(), on_time.rows.size());
  // the catch-up reaches every instant but publishes only the newest (3000 s stopped)
  EXPECT_EQ(on_time.skipped, 0u);
  EXPECT_EQ(piecewise.skipped, 3000u);  // 2001..5000; resumed at 5001
  EXPECT_EQ(piecewise.samples_published, on_time.samples_published - 3000u);
  // each of the 300 setpoints queued in the gap moved the simulation to its arrival first; the
  // first frame on time after the gap found the plant caught up by the tick before it
  EXPECT_EQ(piecewise.caught_up, 300u);
  EXPECT_EQ(on_time.caught_up, 0u);
  double worst_piecewise = 0, worst_held = 0;
  for (std::size_t k = 0; k < on_time.rows.size(); ++k) {
    ASSERT_EQ(piecewise.rows[k].sample, k);
    ASSERT_EQ(piecewise.rows[k].t_s, on_time.rows[k].t_s);
    worst_piecewise = std::max(worst_piecewise, std::abs(piecewise.rows[k].theta_rad - on_time.rows[k].theta_rad));
    worst_held = std::max(worst_held, std::abs(held.rows[k].theta_rad - on_time.rows[k].theta_rad));
    if (piecewise.rows[k].published != (k <= 2000 || k > 5000)) ADD_FAILURE() << "published flag of row " << k;
  }
  // the same steps with the same setpoints: the same trajectory, to the last bit
  EXPECT_EQ(worst_piecewise, 0.0);
  EXPECT_EQ(piecewise.theta_rad, on_time.theta_rad);
  EXPECT_EQ(piecewise.rate_rad_s, on_time.rate_rad_s);
  // holding one setpoint over the gap (no arrival times) leaves the path by degrees
  EXPECT_GT(worst_held, deg_to_rad(1.0)) << rad_to_deg(worst_held);
  RecordProperty("held_max_deviation_deg", std::to_string(rad_to_deg(worst_held)));
}

TEST(PlantNode, AFrameThatArrivedBeforeThePlantsTimeActsAtTheCurrentTime) {
  NodeConfig c;
  c.time_scale = 1000.0;
  c.from_rad = -1.0;
  PlantNode n(Params{}, c);
  Sender s;
  for (int64_t w = 0; w <= 100 * kMs; w += kMs) n.tick(w);  // to 100 s, every sample published
  ASSERT_EQ(n.counters().samples_skipped, 0u);
  n.on_frame(s.setpoint(250.0), 100 * kMs, 40 * kMs);  // arrived at 40 s: never stepped back
  EXPECT_DOUBLE_EQ(n.sim_time_s(), 100.0);
  EXPECT_DOUBLE_EQ(n.plant().actuator().commanded.res_u_ohm, 250.0);
  n.on_frame(s.setpoint(300.0), 200 * kMs, 150 * kMs);  // arrived at 150 s: catch up to it first
  EXPECT_DOUBLE_EQ(n.sim_time_s(), 150.0);
  EXPECT_EQ(n.counters().samples_skipped, 49u);  // 101..149 superseded; 150 held for the tick
  n.tick(200 * kMs);
  EXPECT_DOUBLE_EQ(n.sim_time_s(), 200.0);
  EXPECT_EQ(n.counters().samples_skipped, 99u);
  EXPECT_EQ(n.rows().back().sample, 200u);
  EXPECT_TRUE(n.rows().back().published);
}

TEST(PlantNode, ASampleReportsTheResistanceThatActedUpToItsInstantNotOneThatArrivedAfter) {
  // Real time, 1 s steps at x1000: a setpoint that arrives 0.2 s (plant) after the sample
  // instant, before the tick that publishes the sample, acts from that instant on; the
  // sample's report still shows the resistance of the step that ended there, the next
  // sample's the new one (the controller's switch model relies on it: firmware/controller.hpp
  // command_switch).
  NodeConfig c;
  c.time_scale = 1000.0;
  c.from_rad = -1.0;
  Params p;
  p.sensor.period_s = 1.0;
  p.plant.step_s = 1.0;
  PlantNode n(p, c);
  Sender s;
  Listener l;
  n.tick(0);
  n.on_frame(s.setpoint(200.0), kMs / 2, kMs / 2);
  for (int64_t w = kMs; w <= 100 * kMs; w += kMs) n.tick(w);
  l.take(n.outbox());
  ASSERT_FALSE(l.actuator.empty());
  EXPECT_NEAR(l.actuator.back().res_applied_ohm, 200.0, 0.01);
  const size_t before = l.actuator.size();
  n.on_frame(s.setpoint(250.0), 101 * kMs + kMs / 4, 101 * kMs + kMs / 5);  // arrived at 101.2 s
  EXPECT_EQ(n.counters().frames_caught_up, 1u);
  n.tick(101 * kMs + kMs / 4);
  n.tick(102 * kMs);
  l.take(n.outbox());
  ASSERT_EQ(l.actuator.size(), before + 2);
  EXPECT_EQ(l.actuator[before].sample_counter, 101u);
  EXPECT_NEAR(l.actuator[before].res_applied_ohm, 200.0, 0.01) << "the step 100..101 s ran on 200 Ohm";
  EXPECT_EQ(l.actuator[before + 1].sample_counter, 102u);
  EXPECT_NEAR(l.actuator[before + 1].res_applied_ohm, 250.0, 0.01);
  EXPECT_NEAR(n.rows()[n.rows().size() - 2].res_applied_ohm, 200.0, 1e-12);
}

}  // namespace
}  // namespace tether::plant
