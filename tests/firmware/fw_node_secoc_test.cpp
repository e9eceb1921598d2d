// FwNode with SecOC authentication (can/codec/secoc.hpp), frames carried over the mem: bus: with
// keys a replayed or forged operator command has no effect and is counted, and the setpoint and
// SimStep frames the node sends are followed by their authenticators; without keys the node
// behaves as before (a replayed operator command is accepted again).
#include <gtest/gtest.h>

#include <atomic>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "can/bus/bus.hpp"
#include "can/bus/pump.hpp"
#include "can/codec/endpoint.hpp"
#include "can/codec/secoc.hpp"
#include "tests/can/codec/secoc_test_keys.hpp"
#include "firmware/fw_node.hpp"

namespace tether::fw {
namespace {

namespace sc = tether::can::secoc;
using sc::testing::fv_at;
using sc::testing::keys_of;
constexpr int64_t kSecocMs = sc::testing::kMs;
using sc::testing::kWallOffsetNs;

struct SecocRig {
  std::string name;
  std::unique_ptr<can::Bus> fw_bus, op_bus;
  std::unique_ptr<FwNode> node;
  can::Sender op_enc;  // the operator tool's E2E counters (fresh per tether-cmd run)
  explicit SecocRig(const sc::KeySet& fw_keys) {
    static std::atomic<int> n{0};
    name = "mem:fwsecoc" + std::to_string(n.fetch_add(1));
    auto a = can::open_bus(name), b = can::open_bus(name);
    EXPECT_TRUE(a.bus && b.bus) << a.error << b.error;
    fw_bus = std::move(a.bus);
    op_bus = std::move(b.bus);
    NodeConfig cfg;
    cfg.keys = fw_keys;
    cfg.freshness_offset_ns = kWallOffsetNs;
    node = std::make_unique<FwNode>(cfg, 0);
  }
  // What the bus carried for one operator command: the command, and its authenticator if signed.
  template <class M> std::vector<::can_frame> command(const M& c, const sc::KeySet& keys, int64_t now_ns) {
    std::vector<::can_frame> out(1);
    EXPECT_EQ(op_enc.encode(c, out[0]), can::EncodeStatus::Ok);
    sc::Signer s(keys);
    ::can_frame a{};
    if (s.sign(out[0], fv_at(now_ns), a)) out.push_back(a);
    return out;
  }
  void send(const std::vector<::can_frame>& frames) {
    for (const auto& f : frames) ASSERT_EQ(op_bus->send(f), can::BusStatus::Ok);
  }
  int commands_taken(int64_t now_ns) {
    can::BusPump pump(*fw_bus);
    pump.receive(0, [&](const can::RxFrame& rx) { node->on_frame(rx.frame, now_ns); });
    node->take_input(now_ns);
    int n = 0;
    can::OperatorCommand c;
    while (node->pop_operator(c)) ++n;
    can::OperatorLaw l;
    while (node->pop_law(l)) ++n;
    return n;
  }
};

const can::OperatorCommand kHold{can::ControllerMode::Hold, 0.1, 0.0, 0.0};

TEST(FwNodeSecOc, WithoutKeysAReplayedOperatorCommandIsAcceptedAgain) {
  SecocRig r(sc::KeySet{});
  const auto captured = r.command(kHold, sc::KeySet{}, 10 * kSecocMs);
  r.send(captured);
  EXPECT_EQ(r.commands_taken(10 * kSecocMs), 1);
  r.send(captured);  // replayed a second later
  EXPECT_EQ(r.commands_taken(1'010 * kSecocMs), 1) << "today's behaviour: the E2E state times out every cycle";
}

TEST(FwNodeSecOc, WithKeysAReplayedOperatorCommandHasNoEffectAndIsCounted) {
  SecocRig r(keys_of(7));
  const auto captured = r.command(kHold, keys_of(7), 10 * kSecocMs);
  ASSERT_EQ(captured.size(), 2u);
  EXPECT_EQ(captured[1].can_id, 0x201u);
  r.send(captured);
  EXPECT_EQ(r.commands_taken(10 * kSecocMs), 1);
  r.send(captured);
  EXPECT_EQ(r.commands_taken(1'010 * kSecocMs), 0);
  EXPECT_EQ(r.node->auth_counters().count(sc::Reject::StaleFreshness), 1u);
  // a new command signed now is taken
  r.send(r.command(kHold, keys_of(7), 2'000 * kSecocMs));
  EXPECT_EQ(r.commands_taken(2'000 * kSecocMs), 1);
  EXPECT_EQ(r.node->auth_counters().verified_total(), 2u);
}

TEST(FwNodeSecOc, WithKeysForgedOperatorCommandsHaveNoEffectAndAreCounted) {
  SecocRig r(keys_of(7));
  r.send(r.command(kHold, sc::KeySet{}, 10 * kSecocMs));  // no authenticator
  r.send(r.command(kHold, keys_of(8), 10 * kSecocMs));    // the wrong key
  EXPECT_EQ(r.commands_taken(10 * kSecocMs), 0);
  EXPECT_EQ(r.commands_taken(600 * kSecocMs), 0);
  const sc::VerifierCounters& ac = r.node->auth_counters();
  EXPECT_EQ(ac.count(sc::Reject::BadMac), 1u);
  EXPECT_EQ(ac.count(sc::Reject::MissingAuth), 2u);
  EXPECT_EQ(r.node->counters().op.total(), 0u) << "the codec never saw them";
}

TEST(FwNodeSecOc, WithKeysSetpointAndSimStepAreFollowedByTheirAuthenticators) {
  SecocRig r(keys_of(7));
  r.node->take_input(50 * kSecocMs);  // the node's newest time: the freshness of what it signs
  ControllerOutput o;
  o.setpoint_valid = true;
  o.command.res_u_ohm = 545.0;
  ASSERT_TRUE(r.node->send_setpoint(o, 3));
  ASSERT_TRUE(r.node->send_status(o, 0, 0));
  ASSERT_TRUE(r.node->send_sim_step(4, 1.0));
  const auto box = r.node->outbox();
  std::vector<uint32_t> ids;
  for (const auto& f : box) ids.push_back(f.can_id);
  EXPECT_EQ(ids, (std::vector<uint32_t>{0x100, 0x101, 0x300, 0x301, 0x302, 0x303, 0x120, 0x121}))
      << "the status frames (0x303 the estimate among them) are not signed";
  EXPECT_EQ(r.node->auth_signed(), 2u);
  sc::Verifier plant_side(keys_of(7));  // what a plant with the key makes of them
  int released = 0;
  for (const auto& f : box) {
    const ::can_frame* out = plant_side.on_frame(f, fv_at(60 * kSecocMs));
    if (out != nullptr && (out->can_id == 0x100 || out->can_id == 0x120)) ++released;
  }
  EXPECT_EQ(released, 2);
  EXPECT_EQ(plant_side.counters().rejected_total(), 0u);
}

TEST(FwNodeSecOc, WithoutKeysNoAuthenticatorIsSentAndAuthenticatorsReceivedAreIgnored) {
  SecocRig r(sc::KeySet{});
  ControllerOutput o;
  o.setpoint_valid = true;
  o.command.res_u_ohm = 545.0;
  ASSERT_TRUE(r.node->send_setpoint(o, 3));
  ASSERT_TRUE(r.node->send_sim_step(4, 1.0));
  ASSERT_EQ(r.node->outbox().size(), 2u);
  EXPECT_FALSE(r.node->authenticating());
  r.send(r.command(kHold, keys_of(7), 10 * kSecocMs));  // a keyed operator, a node without keys
  EXPECT_EQ(r.commands_taken(10 * kSecocMs), 1);
  EXPECT_EQ(r.node->auth_counters().auth_ignored, 1u);
  EXPECT_EQ(r.node->counters().other.total(), 0u) << "the authenticator is not a foreign frame";
}

TEST(FwNodeSecOc, FiltersWithAuthAddTheAuthenticatorsOfEveryConsumedFrame) {
  const auto plain = FwNode::rx_filters();
  const auto with = FwNode::rx_filters_with_auth();
  const can::FrameId verified[] = {can::FrameId::OperatorCommand, can::FrameId::SensorAngle,
                                   can::FrameId::SensorRate,      can::FrameId::SensorTime,
                                   can::FrameId::PlantElectrical, can::FrameId::PlantActuator,
                                   can::FrameId::ConfigDigest,    can::FrameId::HeartbeatPlant,
                                   can::FrameId::OperatorLaw};
  ASSERT_EQ(with.size(), plain.size() + std::size(verified));
  for (std::size_t i = 0; i < plain.size(); ++i) EXPECT_EQ(with[i].can_id, plain[i].can_id);
  for (std::size_t i = 0; i < std::size(verified); ++i) {
    EXPECT_EQ(with[plain.size() + i].can_id, sc::auth_can_id(verified[i]));
    EXPECT_EQ(with[plain.size() + i].can_mask, CAN_SFF_MASK);
  }
}

// The plant's side of the wire: its E2E counters and, with keys, its signer.
struct PlantSide {
  can::Sender enc;
  sc::Signer signer;
  explicit PlantSide(const sc::KeySet& keys) : signer(keys) {}
  template <class M> void put(FwNode& node, const M& m, int64_t now_ns, bool sign = true) {
    ::can_frame f{};
    ASSERT_EQ(enc.encode(m, f), can::EncodeStatus::Ok);
    node.on_frame(f, now_ns);
    ::can_frame a{};
    if (sign && signer.sign(f, fv_at(now_ns), a)) node.on_frame(a, now_ns);
  }
  void sample(FwNode& node, uint16_t k, double t_s, int64_t now_ns) {
    put(node, can::SensorAngle{k, -1.4}, now_ns);
    put(node, can::SensorRate{k, 0.0}, now_ns);
    put(node, can::SensorTime{k, t_s}, now_ns);
  }
};

TEST(FwNodeSecOc, WithKeysSignedSensorSamplesAreDelivered) {
  SecocRig r(keys_of(7));
  PlantSide plant(keys_of(7));
  plant.sample(*r.node, 1, 10.0, 10 * kSecocMs);
  const SensedInput in = r.node->take_input(10 * kSecocMs);
  ASSERT_TRUE(in.has_sample);
  EXPECT_EQ(in.sample_time_s, 10.0);
  EXPECT_EQ(r.node->auth_counters().verified_total(), 3u);
  EXPECT_EQ(r.node->auth_counters().rejected_total(), 0u);
}

TEST(FwNodeSecOc, WithKeysAForgedFarFutureSensorTimeHasNoEffectAndIsCounted) {
  // The campaign's attack: CRC-valid SensorTime frames for the next samples (counter +1), sent
  // without an authenticator right after a genuine sample; the genuine frames still arrive.
  SecocRig r(keys_of(7));
  PlantSide plant(keys_of(7));
  plant.sample(*r.node, 1, 10.0, 10 * kSecocMs);
  ASSERT_TRUE(r.node->take_input(10 * kSecocMs).has_sample);
  can::Sender attacker = plant.enc;  // it has seen the genuine counters: it forges counter + 1
  ::can_frame forged{};
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(attacker.encode(can::SensorTime{static_cast<uint16_t>(2 + i), 6.0e7}, forged), can::EncodeStatus::Ok);
    r.node->on_frame(forged, 11 * kSecocMs);
  }
  plant.sample(*r.node, 2, 20.0, 20 * kSecocMs);
  const SensedInput in = r.node->take_input(20 * kSecocMs);
  ASSERT_TRUE(in.has_sample);
  EXPECT_EQ(in.sample_counter, 2u);
  EXPECT_EQ(in.sample_time_s, 20.0) << "the genuine time, not the forged one";
  EXPECT_EQ(r.node->newest_sample().time_s, 20.0);
  r.node->take_input(600 * kSecocMs);  // the forged frames' hold time has passed
  EXPECT_EQ(r.node->auth_counters().count(sc::Reject::MissingAuth), 3u);
  EXPECT_EQ(r.node->auth_counters().rejected_by_frame[static_cast<std::size_t>(
                sc::protected_index(can::FrameId::SensorTime))][static_cast<std::size_t>(sc::Reject::MissingAuth)],
            3u);
}

TEST(FwNodeSecOc, WithoutKeysAForgedSensorTimeReachesTheController) {
  // Today's behaviour without keys (what the keys above prevent): the forged time is delivered.
  SecocRig r(sc::KeySet{});
  PlantSide plant(sc::KeySet{});
  plant.sample(*r.node, 1, 10.0, 10 * kSecocMs);
  ASSERT_TRUE(r.node->take_input(10 * kSecocMs).has_sample);
  can::Sender attacker = plant.enc;  // counter + 1: the genuine SensorTime is then a repeat
  ::can_frame forged{};
  ASSERT_EQ(attacker.encode(can::SensorTime{2, 6.0e7}, forged), can::EncodeStatus::Ok);
  r.node->on_frame(forged, 11 * kSecocMs);
  plant.sample(*r.node, 2, 20.0, 20 * kSecocMs);
  const SensedInput in = r.node->take_input(20 * kSecocMs);
  ASSERT_TRUE(in.has_sample);
  EXPECT_EQ(in.sample_time_s, 6.0e7);
}

TEST(FwNodeSecOc, WithKeysForgedTelemetryDigestAndHeartbeatHaveNoEffect) {
  SecocRig r(keys_of(7));
  PlantSide plant(keys_of(7));
  PlantSide attacker(sc::KeySet{});
  can::Heartbeat hb;
  hb.node = can::Node::Plant;
  hb.state = can::NodeState::Operational;
  hb.uptime_s = 100;
  plant.put(*r.node, hb, 10 * kSecocMs);
  plant.put(*r.node, can::ConfigDigest{0, 1, 0x1234u}, 10 * kSecocMs);
  EXPECT_TRUE(r.node->plant_digest().complete());
  EXPECT_EQ(r.node->plant_digest().hash[0], 0x1234u);
  // forged: a digest that differs (a DoS: the controller would refuse to run), a BootUp
  // heartbeat (a "restart": SAFE), a telemetry report of an open circuit (the actuator check)
  attacker.put(*r.node, can::ConfigDigest{0, 1, 0xBADu}, 20 * kSecocMs);
  hb.state = can::NodeState::BootUp;
  hb.uptime_s = 0;
  attacker.put(*r.node, hb, 20 * kSecocMs);
  can::PlantElectrical e;
  e.sample_counter = 5;
  e.open_circuit = true;
  can::PlantActuator pa;
  pa.sample_counter = 5;
  attacker.put(*r.node, e, 20 * kSecocMs);
  attacker.put(*r.node, pa, 20 * kSecocMs);
  const SensedInput in = r.node->take_input(600 * kSecocMs);
  EXPECT_EQ(r.node->plant_digest().hash[0], 0x1234u) << "the forged digest was not taken";
  EXPECT_EQ(r.node->plant_digest().frames, 1u);
  EXPECT_FALSE(in.plant_restarted);
  EXPECT_EQ(r.node->counters().plant_restarts, 0u);
  EXPECT_FALSE(in.has_actuator);
  EXPECT_EQ(r.node->auth_counters().count(sc::Reject::MissingAuth), 4u);
  EXPECT_EQ(r.node->auth_counters().verified_total(), 2u);
}

TEST(FwNodeSecOc, WithoutKeysAForgedConfigDigestIsTaken) {
  // Today's behaviour without keys: any node can make the controller see a differing digest.
  SecocRig r(sc::KeySet{});
  PlantSide attacker(sc::KeySet{});
  attacker.put(*r.node, can::ConfigDigest{0, 1, 0xBADu}, 20 * kSecocMs);
  EXPECT_TRUE(r.node->plant_digest().complete());
  EXPECT_EQ(r.node->plant_digest().hash[0], 0xBADu);
}

TEST(FwNodeSecOc, WithKeysOperatorLawIsVerifiedAForgedOrReplayedOneHasNoEffectAndIsCounted) {
  SecocRig r(keys_of(7));
  const can::OperatorLaw mintime{can::LawCode::MinTime, kTargetUnchanged};
  const auto genuine = r.command(mintime, keys_of(7), 10 * kSecocMs);
  ASSERT_EQ(genuine.size(), 2u);
  EXPECT_EQ(genuine[1].can_id, 0x203u) << "OperatorLaw's authenticator";
  r.send(genuine);
  EXPECT_EQ(r.commands_taken(10 * kSecocMs), 1);
  r.send(genuine);  // replayed
  EXPECT_EQ(r.commands_taken(1'010 * kSecocMs), 0);
  r.send(r.command(mintime, sc::KeySet{}, 1'500 * kSecocMs));  // no authenticator
  r.send(r.command(mintime, keys_of(8), 1'500 * kSecocMs));    // the wrong key
  EXPECT_EQ(r.commands_taken(1'500 * kSecocMs), 0);
  EXPECT_EQ(r.commands_taken(2'100 * kSecocMs), 0);
  const sc::VerifierCounters& ac = r.node->auth_counters();
  EXPECT_EQ(ac.count(sc::Reject::StaleFreshness), 1u);
  EXPECT_EQ(ac.count(sc::Reject::BadMac), 1u);
  EXPECT_GE(ac.count(sc::Reject::MissingAuth), 1u);
  EXPECT_EQ(ac.verified_total(), 1u);
}

}  // namespace
}  // namespace tether::fw
