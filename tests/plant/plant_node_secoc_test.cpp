// PlantNode with SecOC authentication (can/codec/secoc.hpp), frames carried over the mem: bus:
// with keys, a counter+1 takeover setpoint, a forged FaultInject and a replayed SimStep have no
// effect and are counted; without keys the plant behaves as before (the same attacks work).
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "can/bus/bus.hpp"
#include "can/bus/pump.hpp"
#include "can/codec/endpoint.hpp"
#include "can/codec/secoc.hpp"
#include "tests/can/codec/secoc_test_keys.hpp"
#include "plant/plant_node.hpp"

namespace tether::plant {
namespace {

namespace cc = tether::can;
namespace sc = tether::can::secoc;
using sc::testing::fv_at;
using sc::testing::keys_of;
using sc::testing::kMs;
using sc::testing::kWallOffsetNs;

// Another node on the bus: its own E2E counters, and a signer when it has keys.
struct Peer {
  std::unique_ptr<cc::Bus> bus;
  cc::Sender enc;
  sc::Signer signer;
  Peer(const std::string& name, const sc::KeySet& keys) : signer(keys) {
    auto o = cc::open_bus(name);
    EXPECT_TRUE(o.bus) << o.error;
    bus = std::move(o.bus);
  }
  // Sends the frame, then (if this peer can sign it) its authenticator.
  void send(const ::can_frame& f, int64_t wall_ns) {
    ASSERT_EQ(bus->send(f), cc::BusStatus::Ok);
    ::can_frame a{};
    if (signer.sign(f, fv_at(wall_ns), a)) {
      ASSERT_EQ(bus->send(a), cc::BusStatus::Ok);
    }
  }
  template <class M> ::can_frame frame(const M& m) {
    ::can_frame f{};
    EXPECT_NE(enc.encode(m, f), cc::EncodeStatus::NotANumber);
    return f;
  }
};

struct Rig {
  std::string name;
  std::unique_ptr<cc::Bus> plant_bus;
  std::unique_ptr<PlantNode> node;
  explicit Rig(const sc::KeySet& plant_keys, bool lockstep = false) {
    static std::atomic<int> n{0};
    name = "mem:plantsecoc" + std::to_string(n.fetch_add(1));
    auto o = cc::open_bus(name);
    EXPECT_TRUE(o.bus) << o.error;
    plant_bus = std::move(o.bus);
    NodeConfig cfg;
    cfg.lockstep = lockstep;
    cfg.keys = plant_keys;
    cfg.freshness_offset_ns = kWallOffsetNs;
    node = std::make_unique<PlantNode>(Params{}, cfg);
    node->tick(0);
    node->outbox().clear();
  }
  void deliver(int64_t wall_ns) {
    cc::BusPump pump(*plant_bus);
    pump.receive(0, [&](const cc::RxFrame& rx) { node->on_frame(rx.frame, wall_ns); });
    node->outbox().clear();
    node->rows().clear();
  }
  double commanded_ohm() const { return node->plant().actuator().commanded.res_u_ohm; }
};

cc::ResistorSetpoint setpoint(double ohm, uint16_t k) { return cc::ResistorSetpoint{false, ohm, k}; }

// Each cycle: the controller's setpoint (and authenticator), then the attacker's copy with the
// alive counter + 1 and its own value. Returns the number of cycles whose applied command was the
// attacker's.
int takeover(Rig& r, Peer& ctl, Peer& attacker, int cycles) {
  int attacker_won = 0;
  for (int i = 0; i < cycles; ++i) {
    const int64_t t = (i + 1) * 10 * kMs;
    ctl.send(ctl.frame(setpoint(100.0 + i, static_cast<uint16_t>(i))), t);
    attacker.enc.e2e_state(cc::FrameId::ResistorSetpoint).counter = ctl.enc.e2e_state(cc::FrameId::ResistorSetpoint).counter;
    attacker.send(attacker.frame(setpoint(5000.0, static_cast<uint16_t>(i))), t);
    r.deliver(t);
    if (r.commanded_ohm() == 5000.0) ++attacker_won;
  }
  return attacker_won;
}

TEST(PlantNodeSecOc, WithoutKeysACounterPlusOneAttackerTakesTheSetpointOver) {
  Rig r(sc::KeySet{});
  Peer ctl(r.name, sc::KeySet{}), attacker(r.name, sc::KeySet{});
  EXPECT_EQ(takeover(r, ctl, attacker, 10), 10) << "today's behaviour: the genuine setpoint is a repeat";
}

TEST(PlantNodeSecOc, WithKeysACounterPlusOneTakeoverHasNoEffectAndIsCounted) {
  Rig r(keys_of(1));
  Peer ctl(r.name, keys_of(1)), attacker(r.name, keys_of(99));  // the attacker has no valid key
  EXPECT_EQ(takeover(r, ctl, attacker, 10), 0);
  EXPECT_EQ(r.commanded_ohm(), 109.0) << "the controller's last setpoint";
  EXPECT_EQ(r.node->counters().setpoints, 10u);
  const sc::VerifierCounters& ac = r.node->auth_counters();
  EXPECT_EQ(ac.verified_total(), 10u);
  EXPECT_EQ(ac.count(sc::Reject::BadMac), 10u) << "the attacker's authenticators";
  // the attacker's frames are dropped without an authenticator once they are too old
  r.node->tick(2'000 * kMs);
  EXPECT_EQ(r.node->auth_counters().count(sc::Reject::MissingAuth), 10u);
  EXPECT_EQ(r.node->counters().rejected_total, 0u) << "the codec never saw a forged frame";
}

TEST(PlantNodeSecOc, WithKeysAnUnauthenticatedSetpointHasNoEffect) {
  Rig r(keys_of(1));
  Peer ctl(r.name, keys_of(1)), attacker(r.name, sc::KeySet{});
  ctl.send(ctl.frame(setpoint(250.0, 1)), 10 * kMs);
  r.deliver(10 * kMs);
  attacker.enc.e2e_state(cc::FrameId::ResistorSetpoint).counter = ctl.enc.e2e_state(cc::FrameId::ResistorSetpoint).counter;
  attacker.send(attacker.frame(setpoint(0.0, 2)), 20 * kMs);
  r.deliver(20 * kMs);
  r.node->tick(600 * kMs);
  EXPECT_EQ(r.commanded_ohm(), 250.0);
  EXPECT_EQ(r.node->auth_counters().count(sc::Reject::MissingAuth), 1u);
}

cc::FaultInject stuck_open() {
  return cc::FaultInject{true, static_cast<uint8_t>(cc::FaultKind::ActuatorStuckOpen), 0.0};
}

TEST(PlantNodeSecOc, WithoutKeysAForgedFaultInjectIsApplied) {
  Rig r(sc::KeySet{});
  Peer attacker(r.name, sc::KeySet{});
  attacker.send(attacker.frame(stuck_open()), 10 * kMs);
  r.deliver(10 * kMs);
  EXPECT_EQ(r.node->counters().faults_applied, 1u) << "today's behaviour";
}

TEST(PlantNodeSecOc, WithKeysAForgedFaultInjectHasNoEffectAndIsCounted) {
  Rig r(keys_of(1));
  Peer attacker(r.name, sc::KeySet{}), forger(r.name, keys_of(42));
  attacker.send(attacker.frame(stuck_open()), 10 * kMs);  // no authenticator
  forger.send(forger.frame(stuck_open()), 10 * kMs);      // authenticator with the wrong key
  r.deliver(10 * kMs);
  r.node->tick(600 * kMs);
  EXPECT_EQ(r.node->counters().faults_applied, 0u);
  EXPECT_EQ(r.node->plant().actuator_fault().kind, ActuatorFault::None);
  const sc::VerifierCounters& ac = r.node->auth_counters();
  EXPECT_EQ(ac.count(sc::Reject::BadMac), 1u);
  EXPECT_EQ(ac.count(sc::Reject::MissingAuth), 2u) << "both forged frames, never authenticated";
  // the operator's genuine, signed injection still works
  Peer op(r.name, keys_of(1));
  op.send(op.frame(stuck_open()), 700 * kMs);
  r.deliver(700 * kMs);
  EXPECT_EQ(r.node->counters().faults_applied, 1u);
}

TEST(PlantNodeSecOc, WithKeysAReplayedSimStepIsStaleAndDoesNotStep) {
  Rig r(keys_of(1), /*lockstep=*/true);
  Peer ctl(r.name, keys_of(1));
  // capture the controller's step 1 pair as an attacker would
  const auto k = static_cast<uint32_t>(r.node->sample_index());
  const ::can_frame step1 = ctl.frame(cc::SimStep{k, 1.0});
  ::can_frame auth1{};
  ASSERT_TRUE(ctl.signer.sign(step1, fv_at(10 * kMs), auth1));
  ASSERT_EQ(ctl.bus->send(step1), cc::BusStatus::Ok);
  ASSERT_EQ(ctl.bus->send(auth1), cc::BusStatus::Ok);
  r.deliver(10 * kMs);
  EXPECT_EQ(r.node->counters().steps, 1u);
  ASSERT_EQ(ctl.bus->send(step1), cc::BusStatus::Ok);  // the replay
  ASSERT_EQ(ctl.bus->send(auth1), cc::BusStatus::Ok);
  r.deliver(20 * kMs);
  EXPECT_EQ(r.node->counters().steps, 1u);
  EXPECT_EQ(r.node->counters().steps_republished, 0u) << "not even taken as a re-publication request";
  EXPECT_EQ(r.node->auth_counters().count(sc::Reject::StaleFreshness), 1u);
}

TEST(PlantNodeSecOc, AuthReceiveFiltersAreTheAuthenticatorsOfTheVerifiedFrames) {
  const std::vector<::can_filter> f = auth_receive_filters();
  ASSERT_EQ(f.size(), kVerifiedFrames.size());
  EXPECT_EQ(f[0].can_id, 0x101u);
  EXPECT_EQ(f[1].can_id, 0x121u);
  EXPECT_EQ(f[2].can_id, 0x211u);
  for (cc::FrameId id : kVerifiedFrames) EXPECT_TRUE(consumes(id));
}

// With keys every frame the plant sends that the controller acts on is followed by its
// authenticator, and a verifier with the controller's keys releases each of them unchanged.
TEST(PlantNodeSecOc, WithKeysEverySensorTelemetryDigestAndHeartbeatFrameIsSigned) {
  NodeConfig cfg;
  cfg.keys = keys_of(3);
  cfg.freshness_offset_ns = kWallOffsetNs;
  PlantNode node(Params{}, cfg);
  node.tick(0);  // BootUp heartbeat, digest, sample 0
  node.tick(1'000'000'000);  // real time: more samples, the next heartbeat and digest
  std::vector<::can_frame> out = node.outbox();
  sc::Verifier fw(keys_of(3));
  std::size_t released = 0, protected_frames = 0;
  std::array<std::size_t, cc::kFrameCount> by_frame{};
  for (std::size_t i = 0; i < out.size(); ++i) {
    const cc::FrameSpec* spec = cc::find_frame(out[i].can_id);
    if (spec == nullptr) continue;  // an authenticator: checked with its frame
    ASSERT_GE(sc::protected_index(spec->key), 0) << spec->name << ": the plant sends only protected frames";
    ++protected_frames;
    ++by_frame[static_cast<std::size_t>(spec->key)];
    ASSERT_LT(i + 1, out.size());
    EXPECT_EQ(out[i + 1].can_id, sc::auth_can_id(spec->key)) << spec->name << " is followed by its authenticator";
    EXPECT_EQ(fw.on_frame(out[i], fv_at(1'000'000'000)), nullptr);
    const ::can_frame* r = fw.on_frame(out[i + 1], fv_at(1'000'000'000));
    ASSERT_NE(r, nullptr) << spec->name;
    EXPECT_EQ(std::memcmp(r->data, out[i].data, 8), 0);
    ++released;
  }
  EXPECT_EQ(out.size(), 2 * protected_frames);
  EXPECT_EQ(released, protected_frames);
  EXPECT_EQ(node.auth_signed(), protected_frames);
  for (cc::FrameId id : kSignedFrames) EXPECT_GT(by_frame[static_cast<std::size_t>(id)], 0u) << cc::frame_spec(id).name;
  EXPECT_EQ(fw.counters().rejected_total(), 0u);
}

TEST(PlantNodeSecOc, AFaultHooksOutOfRangeReadingIsSignedAsSent) {
  // The NaN hook writes a raw value the encoder refuses into SensorAngle: the authenticator is
  // over those bytes, so the controller verifies it and its decoder rejects it as OUT_OF_RANGE.
  NodeConfig cfg;
  cfg.keys = keys_of(3);
  cfg.freshness_offset_ns = kWallOffsetNs;
  PlantNode node(Params{}, cfg);
  node.tick(0);
  cc::FaultInject nan_fault;
  nan_fault.enable = true;
  nan_fault.fault_kind = static_cast<uint8_t>(FaultKind::SensorNaN);
  ASSERT_TRUE(node.apply_fault(nan_fault));
  node.outbox().clear();
  node.tick(1'000'000'000);
  sc::Verifier fw(keys_of(3));
  cc::Receiver rx;
  bool saw = false;
  for (const ::can_frame& f : node.outbox()) {
    const ::can_frame* r = fw.on_frame(f, fv_at(1'000'000'000));
    if (r == nullptr || (r->can_id & CAN_SFF_MASK) != cc::frame_spec(cc::FrameId::SensorAngle).can_id) continue;
    cc::AnyMessage m;
    EXPECT_EQ(rx.receive(*r, m), cc::DecodeStatus::OutOfRange);
    saw = true;
  }
  EXPECT_TRUE(saw);
  EXPECT_EQ(fw.counters().rejected_total(), 0u);
}

TEST(PlantNodeSecOc, WithoutKeysNothingIsSigned) {
  PlantNode node(Params{}, NodeConfig{});
  node.tick(0);
  for (const ::can_frame& f : node.outbox()) EXPECT_NE(cc::find_frame(f.can_id), nullptr);
  EXPECT_EQ(node.auth_signed(), 0u);
}

}  // namespace
}  // namespace tether::plant
