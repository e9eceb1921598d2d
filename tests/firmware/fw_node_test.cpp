// FwNode, the reactive controller node, with its frames carried over the in-process mem: bus
// (a BusPump hands them to on_frame(), the outbox is sent by the test): sensor sample pairing,
// E2E results acted upon, heartbeat liveness and restarts, operator commands, receive filters
// and the frames it sends.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <span>
#include <string>

#include "can/bus/bus.hpp"
#include "can/bus/pump.hpp"
#include "can/codec/messages.hpp"
#include "common/config_digest.hpp"
#include "firmware/cmd_app.hpp"
#include "firmware/fw_node.hpp"

namespace tether::fw {
namespace {

std::string unique_fw_node_bus() {
  static std::atomic<int> n{0};
  return "mem:fwnode" + std::to_string(n.fetch_add(1));
}

constexpr int64_t kS = 1'000'000'000;

// Hands every frame pending on `bus` to the node; returns how many.
int deliver(can::Bus& bus, FwNode& node, int64_t now_ns) {
  can::BusPump pump(bus);
  int n = 0;
  pump.receive(0, [&](const can::RxFrame& rx) {
    node.on_frame(rx.frame, now_ns);
    ++n;
  });
  return n;
}

// Sends the node's outbox on `bus` and clears it.
void flush_outbox(FwNode& node, can::Bus& bus) {
  can::BusPump pump(bus);
  EXPECT_EQ(pump.send(node.outbox(), 0), 0u);
  node.clear_outbox();
}

// The plant's side of the bus: encodes sensor frames with its own E2E sender states.
struct FakePlant {
  std::unique_ptr<can::Bus> bus;
  can::E2ESenderState angle, rate, time, hb;
  can::E2EReceiverState rx_sp;

  ::can_frame angle_frame(uint16_t k, double theta) {
    can::SensorAngle m;
    m.sample_counter = k;
    m.theta_rad = theta;
    ::can_frame f{};
    EXPECT_NE(can::encode(m, angle, f), can::EncodeStatus::NotANumber);
    return f;
  }
  ::can_frame rate_frame(uint16_t k, double rate_rad_s) {
    can::SensorRate m;
    m.sample_counter = k;
    m.rate_rad_s = rate_rad_s;
    ::can_frame f{};
    can::encode(m, rate, f);
    return f;
  }
  ::can_frame time_frame(uint16_t k, double t) {
    can::SensorTime m;
    m.sample_counter = k;
    m.sim_time_s = t;
    ::can_frame f{};
    can::encode(m, time, f);
    return f;
  }
  void send(const ::can_frame& f) { ASSERT_EQ(bus->send(f), can::BusStatus::Ok); }
  void sample(uint16_t k, double t, double theta, double rate_rad_s) {
    send(angle_frame(k, theta));
    send(rate_frame(k, rate_rad_s));
    send(time_frame(k, t));
  }
  void heartbeat(can::NodeState st, uint32_t up) {
    can::Heartbeat h;
    h.node = can::Node::Plant;
    h.state = st;
    h.uptime_s = up;
    ::can_frame f{};
    can::encode(h, hb, f);
    send(f);
  }
};

struct NodeRig {
  std::string name = unique_fw_node_bus();
  FakePlant plant;
  std::unique_ptr<can::Bus> fw_bus;
  std::unique_ptr<FwNode> node;
  NodeRig() {
    auto a = can::open_bus(name);
    auto b = can::open_bus(name);
    EXPECT_TRUE(a.bus && b.bus) << a.error << b.error;
    plant.bus = std::move(a.bus);
    fw_bus = std::move(b.bus);
    node = std::make_unique<FwNode>(NodeConfig{}, 0);
  }
  SensedInput cycle(int64_t now = 0) {
    deliver(*fw_bus, *node, now);
    return node->take_input(now);
  }
  void flush_node() { flush_outbox(*node, *fw_bus); }
};

TEST(FwNode, PairsTheThreeSensorFramesOfOneSampleInAnyOrder) {
  NodeRig r;
  r.plant.send(r.plant.time_frame(7, 7.0));
  r.plant.send(r.plant.rate_frame(7, -2.5e-4));
  SensedInput in = r.cycle();
  EXPECT_FALSE(in.has_sample) << "two of three parts";
  r.plant.send(r.plant.angle_frame(7, -1.2345678));
  in = r.cycle();
  ASSERT_TRUE(in.has_sample);
  EXPECT_EQ(in.sample_counter, 7u);
  EXPECT_NEAR(in.sample_time_s, 7.0, 5e-4);
  EXPECT_NEAR(in.x.theta_rad, -1.2345678, 1e-7);
  EXPECT_NEAR(in.x.rate_rad_s, -2.5e-4, 1e-9);
  EXPECT_EQ(in.e2e_rejected, 0u);
  EXPECT_FALSE(r.cycle().has_sample) << "a sample is delivered once";
}

TEST(FwNode, InterleavedSamplesArePairedByCounterNotByArrival) {
  NodeRig r;
  r.plant.send(r.plant.angle_frame(1, 0.1));
  r.plant.send(r.plant.angle_frame(2, 0.2));
  r.plant.send(r.plant.rate_frame(1, 1e-4));
  r.plant.send(r.plant.rate_frame(2, 2e-4));
  r.plant.send(r.plant.time_frame(1, 1.0));
  r.plant.send(r.plant.time_frame(2, 2.0));
  const SensedInput in = r.cycle();
  ASSERT_TRUE(in.has_sample);
  EXPECT_EQ(in.sample_counter, 2u) << "the newest complete sample";
  EXPECT_NEAR(in.x.theta_rad, 0.2, 1e-7);
  EXPECT_NEAR(in.x.rate_rad_s, 2e-4, 1e-9);
  EXPECT_EQ(r.node->counters().samples_superseded, 1u);
  EXPECT_EQ(r.node->counters().samples_complete, 2u);
}

TEST(FwNode, RepublishedSampleIsNotDeliveredTwice) {
  NodeRig r;
  r.plant.sample(5, 5.0, 0.5, 0.0);
  ASSERT_TRUE(r.cycle().has_sample);
  r.plant.sample(5, 5.0, 0.5, 0.0);  // lockstep re-publication (fresh E2E counters)
  const SensedInput in = r.cycle();
  EXPECT_FALSE(in.has_sample);
  EXPECT_EQ(in.e2e_rejected, 0u);
  EXPECT_EQ(r.node->counters().samples_republished, 1u);
  r.plant.sample(6, 6.0, 0.5, 0.0);
  EXPECT_TRUE(r.cycle().has_sample);
}

TEST(FwNode, CorruptFrameIsCountedNotUsedAndRaisesTheE2eInput) {
  NodeRig r;
  r.plant.sample(1, 1.0, 0.1, 0.0);
  ASSERT_TRUE(r.cycle().has_sample);
  ::can_frame bad = r.plant.angle_frame(2, 0.2);
  bad.data[5] ^= 0x10;  // one flipped payload bit: the CRC must catch it
  r.plant.send(bad);
  r.plant.send(r.plant.rate_frame(2, 0.0));
  r.plant.send(r.plant.time_frame(2, 2.0));
  const SensedInput in = r.cycle();
  EXPECT_FALSE(in.has_sample) << "the corrupt part never completes the sample";
  EXPECT_EQ(in.e2e_rejected, 1u);
  EXPECT_EQ(r.node->counters().sensor.by_status[static_cast<size_t>(can::DecodeStatus::WrongCrc)],
            1u);
  EXPECT_EQ(r.cycle().e2e_rejected, 0u) << "per-cycle count resets";
}

TEST(FwNode, RepeatedFrameIsIgnoredAndReportedAsSequenceNotCorruption) {
  NodeRig r;
  const ::can_frame a = r.plant.angle_frame(1, 0.1);
  r.plant.send(a);
  r.plant.send(a);  // bus duplicate: same alive counter
  r.plant.send(r.plant.rate_frame(1, 0.0));
  r.plant.send(r.plant.time_frame(1, 1.0));
  const SensedInput in = r.cycle();
  EXPECT_TRUE(in.has_sample);
  EXPECT_EQ(in.e2e_rejected, 0u);
  EXPECT_EQ(in.e2e_sequence, 1u);
  EXPECT_EQ(r.node->counters().sensor.by_status[static_cast<size_t>(can::DecodeStatus::Repeated)],
            1u);
}

TEST(FwNode, LostFramesAreAcceptedAndCountedWrongSequenceIsRejected) {
  NodeRig r;
  r.plant.sample(1, 1.0, 0.1, 0.0);
  ASSERT_TRUE(r.cycle().has_sample);
  r.plant.angle_frame(2, 0.0);  // encoded, never sent: one lost angle frame
  r.plant.sample(3, 3.0, 0.1, 0.0);
  SensedInput in = r.cycle();
  EXPECT_TRUE(in.has_sample);
  EXPECT_EQ(in.e2e_rejected, 0u);
  EXPECT_EQ(r.node->counters().lost_frames, 1u);
  for (int i = 0; i < 5; ++i) r.plant.angle_frame(4, 0.0);  // 5 lost: beyond max delta 3
  r.plant.sample(4, 4.0, 0.1, 0.0);
  in = r.cycle();
  EXPECT_FALSE(in.has_sample);
  EXPECT_EQ(in.e2e_rejected, 0u) << "not corrupt";
  EXPECT_EQ(in.e2e_sequence, 1u) << "out of sequence (advisory)";
  EXPECT_EQ(
      r.node->counters().sensor.by_status[static_cast<size_t>(can::DecodeStatus::WrongSequence)],
      1u);
  r.plant.sample(5, 5.0, 0.1, 0.0);
  EXPECT_TRUE(r.cycle().has_sample) << "resynchronised";
}

TEST(FwNode, DropoutTimesOutE2eSoTheFirstFrameAfterItIsAccepted) {
  NodeRig r;
  r.plant.sample(1, 1.0, 0.1, 0.0);
  ASSERT_TRUE(r.cycle().has_sample);
  for (int i = 0; i < 10; ++i) {
    r.plant.sample(static_cast<uint16_t>(2 + i), 2.0 + i, 0.1, 0.0);  // lost on the way
  }
  // Drop everything that is queued (simulating a dropout of the sensor frames).
  can::RxFrame junk{};
  while (r.fw_bus->receive(junk, 0) == can::BusStatus::Ok) {
  }
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(r.cycle().has_sample);
  r.plant.sample(20, 20.0, 0.1, 0.0);
  const SensedInput in = r.cycle();
  EXPECT_TRUE(in.has_sample);
  EXPECT_EQ(in.e2e_rejected, 0u) << "Initial after timeout, not WrongSequence";
}

TEST(FwNode, OutOfRangeSensorFrameIsAnInvalidReadingNotAnE2eError) {
  NodeRig r;
  ::can_frame f = r.plant.angle_frame(1, 0.0);
  // Raw theta at the top of its 26-bit field (beyond +pi), CRC recomputed: a NaN the plant
  // put on the wire as an out-of-range value.
  f.data[4] = 0xFF;
  f.data[5] = 0xFF;
  f.data[6] = 0xFF;
  f.data[7] = 0x01;
  f.data[0] = can::e2e_crc(can::frame_spec(can::FrameId::SensorAngle).data_id,
                           std::span<const uint8_t>(f.data, f.can_dlc));
  r.plant.send(f);
  const SensedInput in = r.cycle();
  EXPECT_EQ(in.invalid_frames, 1u);
  EXPECT_EQ(in.e2e_rejected, 0u);
  EXPECT_EQ(
      r.node->counters().sensor.by_status[static_cast<size_t>(can::DecodeStatus::OutOfRange)], 1u);
}

TEST(FwNode, HeartbeatLivenessAndRestartDetection) {
  NodeRig r;
  EXPECT_TRUE(r.cycle(1 * kS).plant_alive) << "grace period after start";
  EXPECT_FALSE(r.cycle(4 * kS).plant_alive) << "never seen for 3.5 s";
  r.plant.heartbeat(can::NodeState::BootUp, 0);
  EXPECT_TRUE(r.cycle(5 * kS).plant_alive);
  r.plant.heartbeat(can::NodeState::Operational, 1);
  SensedInput in = r.cycle(6 * kS);
  EXPECT_TRUE(in.plant_alive);
  EXPECT_FALSE(in.plant_restarted);
  EXPECT_TRUE(r.cycle(9 * kS).plant_alive);
  EXPECT_FALSE(r.cycle(static_cast<int64_t>(9.6 * kS)).plant_alive) << "3.6 s since the last";
  EXPECT_EQ(r.node->counters().heartbeat_losses, 2u);
  r.plant.heartbeat(can::NodeState::BootUp, 0);  // restarted plant
  in = r.cycle(10 * kS);
  EXPECT_TRUE(in.plant_alive);
  EXPECT_TRUE(in.plant_restarted);
  EXPECT_FALSE(r.cycle(10 * kS).plant_restarted) << "reported once";
  EXPECT_EQ(r.node->counters().plant_restarts, 1u);
}

TEST(FwNode, FreshSamplesWithAdvancingCountersAreLivenessEvidence) {
  NodeRig r;
  r.plant.heartbeat(can::NodeState::BootUp, 0);
  r.plant.heartbeat(can::NodeState::Operational, 0);
  EXPECT_TRUE(r.cycle(0).plant_alive);
  EXPECT_FALSE(r.cycle(4 * kS).plant_alive) << "no heartbeat, no sample for 4 s (frozen plant)";
  // The plant resumes: its next heartbeat is up to 1 s of wall time away, its first new sample
  // is here now.
  r.plant.sample(1, 10.0, -0.5, 0.0);
  SensedInput in = r.cycle(5 * kS);
  EXPECT_TRUE(in.has_sample);
  EXPECT_TRUE(in.plant_alive);
  r.plant.sample(2, 20.0, -0.5, 0.0);
  EXPECT_TRUE(r.cycle(8 * kS).plant_alive);
  // A re-publication of the same sample (lockstep) is not new evidence.
  r.plant.sample(2, 20.0, -0.5, 0.0);
  EXPECT_FALSE(r.cycle(static_cast<int64_t>(11.6 * kS)).plant_alive) << "3.6 s since sample 2";
  // An incomplete sample (two of three parts) is not evidence either.
  r.plant.send(r.plant.angle_frame(3, -0.5));
  r.plant.send(r.plant.rate_frame(3, 0.0));
  EXPECT_FALSE(r.cycle(12 * kS).plant_alive);
  EXPECT_EQ(r.node->counters().heartbeat_losses, 2u);
}

TEST(FwNode, OperatorCommandsAreQueuedAndTranslatedWithUnchangedMarkers) {
  NodeRig r;
  auto op_bus = can::open_bus(r.name);
  ASSERT_TRUE(op_bus.bus);
  FwNode op(NodeConfig{}, 0);
  OperatorRequest q;
  q.set_target = true;
  q.target_rad = deg_to_rad(-20.0);
  ASSERT_TRUE(op.send_operator(to_command(q)));
  flush_outbox(op, *op_bus.bus);
  r.cycle();
  can::OperatorCommand got;
  ASSERT_TRUE(r.node->pop_operator(got));
  const OperatorRequest back = to_request(got);
  EXPECT_EQ(back.mode, ModeRequest::None);
  EXPECT_TRUE(back.set_target);
  EXPECT_NEAR(back.target_rad, q.target_rad, 1e-6);
  EXPECT_FALSE(back.set_gains);
  EXPECT_FALSE(r.node->pop_operator(got));

  // A second, separate tether-cmd run starts its alive counter at 0 again: accepted.
  FwNode op2(NodeConfig{}, 0);
  OperatorRequest g;
  g.mode = ModeRequest::Hold;
  g.set_gains = true;
  g.wn_rad_s = 2e-4;
  g.zeta = 1.5;
  ASSERT_TRUE(op2.send_operator(to_command(g)));
  flush_outbox(op2, *op_bus.bus);
  r.cycle();
  ASSERT_TRUE(r.node->pop_operator(got));
  const OperatorRequest back2 = to_request(got);
  EXPECT_EQ(back2.mode, ModeRequest::Hold);
  EXPECT_FALSE(back2.set_target);
  EXPECT_TRUE(back2.set_gains);
  EXPECT_NEAR(back2.wn_rad_s, 2e-4, 1e-7);
  EXPECT_NEAR(back2.zeta, 1.5, 0.005);
  EXPECT_EQ(r.node->counters().op.rejected(), 0u);

  for (int i = 0; i < 10; ++i) op2.send_operator(to_command(g));  // burst: queue of 8
  flush_outbox(op2, *op_bus.bus);
  r.cycle();
  int n = 0;
  while (r.node->pop_operator(got)) ++n;
  EXPECT_EQ(n, 8);
  EXPECT_EQ(r.node->counters().op_queue_overflow, 2u);
}

TEST(FwNode, FiltersLetOnlyTheControllersInputsThrough) {
  NodeRig r;
  ASSERT_TRUE(r.fw_bus->set_filters(FwNode::rx_filters()));
  can::PlantElectrical pe;
  ::can_frame f{};
  can::E2ESenderState tx;
  can::encode(pe, tx, f);
  r.plant.send(f);
  r.plant.heartbeat(can::NodeState::BootUp, 0);
  r.plant.sample(1, 1.0, 0.1, 0.0);
  can::PlantActuator pa;
  can::encode(pa, tx, f);
  r.plant.send(f);
  ::can_frame foreign{};
  foreign.can_id = 0x000;  // a babbling node on the highest-priority id
  r.plant.send(foreign);
  foreign.can_id = 0x0FF;
  r.plant.send(foreign);
  foreign.can_id = 0x5FF;  // undefined, low priority: filtered out
  r.plant.send(foreign);
  EXPECT_EQ(deliver(*r.fw_bus, *r.node, 0), 8)
      << "3 sensor frames, heartbeat, PlantElectrical, PlantActuator, 2 foreign";
  EXPECT_EQ(r.node->counters().other.total(), 4u) << "telemetry (actuator check) and foreign";
  EXPECT_EQ(r.node->counters().foreign_high_priority, 2u);
  EXPECT_EQ(r.node->take_input(0).foreign_frames, 2u);
  EXPECT_EQ(r.node->take_input(0).foreign_frames, 0u) << "counted per cycle";
}

TEST(FwNode, ReceiveFiltersAreTheCatalogueFramesAddressedToTheControllerPlusTheForeignRange) {
  const auto filters = FwNode::rx_filters();
  ASSERT_EQ(filters.size(), 10u);
  for (size_t i = 0; i + 1 < filters.size(); ++i) {
    const can::FrameSpec* spec = can::find_frame(filters[i].can_id);
    ASSERT_NE(spec, nullptr) << std::hex << filters[i].can_id;
    EXPECT_NE(spec->receivers & can::node_bit(can::Node::Controller), 0) << spec->name;
    EXPECT_NE(spec->sender, can::Node::Controller) << spec->name;
    EXPECT_EQ(filters[i].can_mask, CAN_SFF_MASK) << spec->name;
  }
  const ::can_filter foreign = filters.back();
  for (uint32_t id : {0x000u, 0x07Fu, 0x0FFu}) EXPECT_EQ(id & foreign.can_mask, foreign.can_id) << id;
  for (uint32_t id : {0x100u, 0x110u, 0x500u, 0x5FFu}) EXPECT_NE(id & foreign.can_mask, foreign.can_id) << id;
}

TEST(FwNode, OutboxKeepsFramesInOrderUntilClearedAndRefusesWhenFull) {
  NodeRig r;
  for (size_t i = 0; i < FwNode::kOutboxCapacity; ++i) {
    ASSERT_TRUE(r.node->send_heartbeat(can::NodeState::Operational, static_cast<uint32_t>(i)));
  }
  EXPECT_FALSE(r.node->send_sim_step(1, 1.0)) << "full";
  EXPECT_EQ(r.node->counters().tx_failed, 1u);
  EXPECT_EQ(r.node->counters().tx_frames, FwNode::kOutboxCapacity);
  ASSERT_EQ(r.node->outbox().size(), FwNode::kOutboxCapacity);
  EXPECT_EQ(r.node->outbox().front().can_id, can::frame_spec(can::FrameId::HeartbeatController).can_id);
  r.node->clear_outbox();
  EXPECT_TRUE(r.node->outbox().empty());
  // The refused SimStep did not move its alive counter: the first one sent is the first one.
  ASSERT_TRUE(r.node->send_sim_step(1, 1.0));
  can::SimStep st;
  can::E2EReceiverState rx;
  ASSERT_EQ(can::decode(r.node->outbox().front(), rx, st), can::DecodeStatus::OkInitial);
  EXPECT_EQ(r.node->outbox().front().data[1] & 0x0F, 0) << "alive counter 0";
  EXPECT_EQ(st.step_index, 1u);
  r.node->count_send_failures(2);
  r.node->count_receive_error();
  EXPECT_EQ(r.node->counters().tx_failed, 3u);
  EXPECT_EQ(r.node->counters().rx_errors, 1u);
}

TEST(FwNode, LockstepProgressIsSeenWithoutAValidSample) {
  NodeRig r;
  EXPECT_FALSE(r.node->plant_reached(1));
  r.plant.send(r.plant.rate_frame(1, 0.0));  // angle part invalid/missing: no sample
  r.cycle();
  EXPECT_TRUE(r.node->plant_reached(1));
  EXPECT_FALSE(r.node->plant_reached(2));
  can::PlantElectrical pe;
  pe.sample_counter = 2;  // sensor dropout: only telemetry shows the step
  ::can_frame f{};
  can::E2ESenderState tx;
  can::encode(pe, tx, f);
  r.plant.send(f);
  r.cycle();
  EXPECT_TRUE(r.node->plant_reached(2));
  EXPECT_TRUE(r.node->plant_reached(258)) << "telemetry counter is 8 bits";
}

// The lockstep driver's evidence that the plant answered a re-publication request: the time of
// the plant's newest sensor or telemetry frame, a re-publication of a sample already taken
// included; a frame that fails its CRC is no answer.
TEST(FwNode, LastPartTimeFollowsThePlantsNewestFrameIncludingARepublication) {
  NodeRig r;
  EXPECT_EQ(r.node->last_part_ns(), 0);
  r.plant.sample(5, 5.0, 0.5, 0.0);
  ASSERT_TRUE(r.cycle(10).has_sample);
  EXPECT_EQ(r.node->last_part_ns(), 10);
  r.plant.sample(5, 5.0, 0.5, 0.0);  // re-published: no new sample, but an answer
  EXPECT_FALSE(r.cycle(20).has_sample);
  EXPECT_EQ(r.node->last_part_ns(), 20);
  ::can_frame bad = r.plant.rate_frame(6, 0.0);
  bad.data[1] ^= 0x40;  // CRC no longer matches
  r.plant.send(bad);
  r.cycle(30);
  EXPECT_EQ(r.node->last_part_ns(), 20) << "a corrupt frame is not the plant's answer";
  can::PlantElectrical pe;
  pe.sample_counter = 6;
  ::can_frame f{};
  can::E2ESenderState tx;
  can::encode(pe, tx, f);
  r.plant.send(f);
  r.cycle(40);
  EXPECT_EQ(r.node->last_part_ns(), 40) << "telemetry answers too (sensor dropout)";
}

TEST(FwNode, SetpointAndStatusFramesDecodeOnTheOtherSide) {
  NodeRig r;
  ControllerOutput o;
  o.mode = Mode::Maneuver;
  o.setpoint_valid = true;
  o.command = ResistorInput{false, 321.125};
  o.res_u_unclamped_ohm = -1234.4;
  o.saturation = Saturation::Low;
  o.fault_flags = kFaultStale | kFaultE2e;
  o.target_rad = deg_to_rad(-14.08);
  ASSERT_TRUE(r.node->send_setpoint(o, 42));
  ASSERT_TRUE(r.node->send_status(o, 17, 123'456));
  EXPECT_EQ(r.node->outbox().size(), 5u) << "setpoint and four status frames";
  r.flush_node();
  StatusListener listener;
  StatusView v;
  bool got_status = false, got_sp = false;
  can::RxFrame rx{};
  while (r.plant.bus->receive(rx, 0) == can::BusStatus::Ok) {
    if (rx.frame.can_id == can::frame_spec(can::FrameId::ResistorSetpoint).can_id) {
      can::ResistorSetpoint sp;
      ASSERT_TRUE(can::accepted(can::decode(rx.frame, r.plant.rx_sp, sp)));
      EXPECT_NEAR(sp.res_u_ohm, 321.125, 1e-3);
      EXPECT_FALSE(sp.open_circuit);
      EXPECT_EQ(sp.sample_counter, 42);
      got_sp = true;
    }
    if (listener.handle(rx.frame, v)) got_status = true;
  }
  ASSERT_TRUE(got_sp);
  ASSERT_TRUE(got_status);
  EXPECT_EQ(v.mode, Mode::Maneuver);
  EXPECT_NEAR(v.target_rad, o.target_rad, 1e-7);
  EXPECT_EQ(v.saturation, Saturation::Low);
  EXPECT_EQ(v.fault_flags, kFaultStale | kFaultE2e);
  EXPECT_NEAR(v.res_u_cmd_ohm, 321.13, 0.01);
  EXPECT_NEAR(v.res_u_unclamped_ohm, -1234.0, 1.0);
  EXPECT_EQ(v.cycle_slips, 17u);
  EXPECT_EQ(v.worst_exec_us, 123u);
  EXPECT_TRUE(v.estimate_seen) << "the estimate frame follows the status";
  EXPECT_EQ(v.estimate.state, can::EstimatorMode::Off);

  o.setpoint_valid = false;
  EXPECT_FALSE(r.node->send_setpoint(o, 43)) << "no setpoint in BOOT";
  o.res_u_unclamped_ohm = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(r.node->send_status(o, 0, 0)) << "a NaN diagnostic never blocks the status";
}

}  // namespace
}  // namespace tether::fw

namespace tether::fw {
namespace {

TEST(FwNode, PlantTelemetryPairIsHandedOverOnceAsAnActuatorReport) {
  NodeRig r;
  can::E2ESenderState tx_pe, tx_pa;
  ::can_frame f{};
  can::PlantElectrical pe;
  pe.sample_counter = 9;
  pe.setpoint_lost = true;
  pe.open_circuit = false;
  can::encode(pe, tx_pe, f);
  r.plant.send(f);
  EXPECT_FALSE(r.cycle().has_actuator) << "one of two parts";
  can::PlantActuator pa;
  pa.sample_counter = 9;
  pa.res_applied_ohm = 321.25;
  can::encode(pa, tx_pa, f);
  r.plant.send(f);
  const SensedInput in = r.cycle();
  ASSERT_TRUE(in.has_actuator);
  EXPECT_NEAR(in.res_applied_ohm, 321.25, 0.005);
  EXPECT_TRUE(in.setpoint_lost);
  EXPECT_FALSE(in.open_circuit);
  EXPECT_FALSE(r.cycle().has_actuator) << "a report is delivered once";
  EXPECT_EQ(r.node->counters().actuator_reports, 1u);
}

}  // namespace
}  // namespace tether::fw

// ---- configuration digest (socket-free: on_frame only) ---------------------------------------

namespace tether::fw {
namespace {
::can_frame digest_frame(can::E2ESenderState& tx, uint8_t index, uint8_t count, uint32_t hash) {
  ::can_frame f{};
  EXPECT_EQ(can::encode(can::ConfigDigest{index, count, hash}, tx, f), can::EncodeStatus::Ok);
  return f;
}
}  // namespace

TEST(FwNode, ConfigDigestIsCompleteOnlyOnceEveryAnnouncedItemArrived) {
  FwNode node(NodeConfig{}, 0);
  can::E2ESenderState tx;
  EXPECT_FALSE(node.plant_digest().complete()) << "nothing received";
  node.on_frame(digest_frame(tx, 0, 3, 0xA0), 0);
  node.on_frame(digest_frame(tx, 2, 3, 0xA2), 0);
  EXPECT_FALSE(node.plant_digest().complete()) << "item 1 missing";
  node.on_frame(digest_frame(tx, 1, 3, 0xA1), 0);
  ASSERT_TRUE(node.plant_digest().complete());
  EXPECT_EQ(node.plant_digest().count, 3);
  EXPECT_EQ(node.plant_digest().hash[0], 0xA0u);
  EXPECT_EQ(node.plant_digest().hash[1], 0xA1u);
  EXPECT_EQ(node.plant_digest().hash[2], 0xA2u);
  EXPECT_EQ(node.plant_digest().frames, 3u);
  node.on_frame(digest_frame(tx, 0, 4, 0xB0), 0);
  EXPECT_FALSE(node.plant_digest().complete()) << "another count starts the digest afresh";
  EXPECT_EQ(node.plant_digest().count, 4);
}

TEST(FwNode, ConfigDigestWithABadCrcIsNotStored) {
  FwNode node(NodeConfig{}, 0);
  can::E2ESenderState tx;
  ::can_frame f = digest_frame(tx, 0, 1, 0x1234);
  f.data[0] ^= 0xFF;
  node.on_frame(f, 0);
  EXPECT_FALSE(node.plant_digest().complete());
  EXPECT_EQ(node.plant_digest().frames, 0u);
}

TEST(FwNode, PlantDigestOfTheSameParametersAgreesAndOfAnotherResUMaxNamesIt) {
  Params plant_params;
  plant_params.actuator.res_u_max_ohm = 5000.0;
  FwNode node(NodeConfig{}, 0);
  can::E2ESenderState tx;
  const SharedConfig theirs{plant_params, true};
  for (std::size_t i = 0; i < kSharedValues.size(); ++i) {
    node.on_frame(digest_frame(tx, static_cast<uint8_t>(i), static_cast<uint8_t>(kSharedValues.size()),
                               shared_value_hash(i, theirs)),
                  0);
  }
  const PlantDigest& d = node.plant_digest();
  ASSERT_TRUE(d.complete());
  const std::span<const uint32_t> got(d.hash.data(), d.count);
  EXPECT_EQ(describe_digest_mismatch(d.count, got, SharedConfig{plant_params, true}, "the plant"), "");
  EXPECT_EQ(describe_digest_mismatch(d.count, got, SharedConfig{Params{}, true}, "the plant"),
            "actuator.res_u_max_ohm (here 100000, the plant's differs)");
  EXPECT_EQ(describe_digest_mismatch(d.count, got, SharedConfig{plant_params, false}, "the plant"),
            "mode.lockstep (here 0, the plant's differs)");
  EXPECT_EQ(describe_digest_mismatch(2, got, SharedConfig{plant_params, true}, "the plant"),
            "the number of shared values (here 5, the plant's 2)");
}

}  // namespace tether::fw
