// FwNode with SecOC authentication (can/codec/secoc.hpp), frames carried over the mem: bus: with
// keys a replayed or forged operator command has no effect and is counted, and the setpoint and
// SimStep frames the node sends are followed by their authenticators; without keys the node
// behaves as before (a replayed operator command is accepted again).
#include <gtest/gtest.h>

#include <atomic>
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
using sc::testing::kMs;
using sc::testing::kWallOffsetNs;

struct Rig {
  std::string name;
  std::unique_ptr<can::Bus> fw_bus, op_bus;
  std::unique_ptr<FwNode> node;
  can::Sender op_enc;  // the operator tool's E2E counters (fresh per tether-cmd run)
  explicit Rig(const sc::KeySet& fw_keys) {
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
  std::vector<::can_frame> command(const can::OperatorCommand& c, const sc::KeySet& keys, int64_t now_ns) {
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
    return n;
  }
};

const can::OperatorCommand kHold{can::ControllerMode::Hold, 0.1, 0.0, 0.0};

TEST(FwNodeSecOc, WithoutKeysAReplayedOperatorCommandIsAcceptedAgain) {
  Rig r(sc::KeySet{});
  const auto captured = r.command(kHold, sc::KeySet{}, 10 * kMs);
  r.send(captured);
  EXPECT_EQ(r.commands_taken(10 * kMs), 1);
  r.send(captured);  // replayed a second later
  EXPECT_EQ(r.commands_taken(1'010 * kMs), 1) << "today's behaviour: the E2E state times out every cycle";
}

TEST(FwNodeSecOc, WithKeysAReplayedOperatorCommandHasNoEffectAndIsCounted) {
  Rig r(keys_of(7));
  const auto captured = r.command(kHold, keys_of(7), 10 * kMs);
  ASSERT_EQ(captured.size(), 2u);
  EXPECT_EQ(captured[1].can_id, 0x201u);
  r.send(captured);
  EXPECT_EQ(r.commands_taken(10 * kMs), 1);
  r.send(captured);
  EXPECT_EQ(r.commands_taken(1'010 * kMs), 0);
  EXPECT_EQ(r.node->auth_counters().count(sc::Reject::StaleFreshness), 1u);
  // a new command signed now is taken
  r.send(r.command(kHold, keys_of(7), 2'000 * kMs));
  EXPECT_EQ(r.commands_taken(2'000 * kMs), 1);
  EXPECT_EQ(r.node->auth_counters().verified_total(), 2u);
}

TEST(FwNodeSecOc, WithKeysForgedOperatorCommandsHaveNoEffectAndAreCounted) {
  Rig r(keys_of(7));
  r.send(r.command(kHold, sc::KeySet{}, 10 * kMs));  // no authenticator
  r.send(r.command(kHold, keys_of(8), 10 * kMs));    // the wrong key
  EXPECT_EQ(r.commands_taken(10 * kMs), 0);
  EXPECT_EQ(r.commands_taken(600 * kMs), 0);
  const sc::VerifierCounters& ac = r.node->auth_counters();
  EXPECT_EQ(ac.count(sc::Reject::BadMac), 1u);
  EXPECT_EQ(ac.count(sc::Reject::MissingAuth), 2u);
  EXPECT_EQ(r.node->counters().op.total(), 0u) << "the codec never saw them";
}

TEST(FwNodeSecOc, WithKeysSetpointAndSimStepAreFollowedByTheirAuthenticators) {
  Rig r(keys_of(7));
  r.node->take_input(50 * kMs);  // the node's newest time: the freshness of what it signs
  ControllerOutput o;
  o.setpoint_valid = true;
  o.command.res_u_ohm = 545.0;
  ASSERT_TRUE(r.node->send_setpoint(o, 3));
  ASSERT_TRUE(r.node->send_status(o, 0, 0));
  ASSERT_TRUE(r.node->send_sim_step(4, 1.0));
  const auto box = r.node->outbox();
  std::vector<uint32_t> ids;
  for (const auto& f : box) ids.push_back(f.can_id);
  EXPECT_EQ(ids, (std::vector<uint32_t>{0x100, 0x101, 0x300, 0x301, 0x302, 0x120, 0x121}));
  EXPECT_EQ(r.node->auth_signed(), 2u);
  sc::Verifier plant_side(keys_of(7));  // what a plant with the key makes of them
  int released = 0;
  for (const auto& f : box) {
    const ::can_frame* out = plant_side.on_frame(f, fv_at(60 * kMs));
    if (out != nullptr && (out->can_id == 0x100 || out->can_id == 0x120)) ++released;
  }
  EXPECT_EQ(released, 2);
  EXPECT_EQ(plant_side.counters().rejected_total(), 0u);
}

TEST(FwNodeSecOc, WithoutKeysNoAuthenticatorIsSentAndAuthenticatorsReceivedAreIgnored) {
  Rig r(sc::KeySet{});
  ControllerOutput o;
  o.setpoint_valid = true;
  o.command.res_u_ohm = 545.0;
  ASSERT_TRUE(r.node->send_setpoint(o, 3));
  ASSERT_TRUE(r.node->send_sim_step(4, 1.0));
  ASSERT_EQ(r.node->outbox().size(), 2u);
  EXPECT_FALSE(r.node->authenticating());
  r.send(r.command(kHold, keys_of(7), 10 * kMs));  // a keyed operator, a node without keys
  EXPECT_EQ(r.commands_taken(10 * kMs), 1);
  EXPECT_EQ(r.node->auth_counters().auth_ignored, 1u);
  EXPECT_EQ(r.node->counters().other.total(), 0u) << "the authenticator is not a foreign frame";
}

TEST(FwNodeSecOc, FiltersWithAuthAddTheOperatorCommandsAuthenticator) {
  const auto plain = FwNode::rx_filters();
  const auto with = FwNode::rx_filters_with_auth();
  ASSERT_EQ(with.size(), plain.size() + 1);
  for (std::size_t i = 0; i < plain.size(); ++i) EXPECT_EQ(with[i].can_id, plain[i].can_id);
  EXPECT_EQ(with.back().can_id, sc::auth_can_id(can::FrameId::OperatorCommand));
  EXPECT_EQ(with.back().can_mask, CAN_SFF_MASK);
}

}  // namespace
}  // namespace tether::fw
