#include "can/gw/gateway.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <string>

#include "can/bus/bus.hpp"
#include "can/bus/unix_bus.hpp"
#include "tests/can/bus/unix_test_util.hpp"

namespace tether::can::gw {
namespace {

constexpr int64_t kGatewayMs = 1'000'000;

// Each test uses its own pair of mem: bus names so that tests never see each other's frames.
struct Rig {
  explicit Rig(const std::string& tag)
      : ctl(must_open("mem:gwa-" + tag)), port_a(must_open("mem:gwa-" + tag)),
        port_b(must_open("mem:gwb-" + tag)), plant(must_open("mem:gwb-" + tag)), imp(11),
        gw(*port_a, *port_b, imp) {}
  static std::unique_ptr<Bus> must_open(const std::string& spec) {
    auto r = open_bus(spec);
    EXPECT_TRUE(r.bus) << spec << ": " << r.error;
    return std::move(r.bus);
  }
  std::unique_ptr<Bus> ctl, port_a, port_b, plant;
  Impairer imp;
  Gateway gw;
};

::can_frame gateway_frame(uint32_t id, uint8_t tag) {
  ::can_frame f{};
  f.can_id = id;
  f.len = 2;
  f.data[0] = tag;
  f.data[1] = 0x5A;
  return f;
}

std::vector<::can_frame> all(Bus& b) {
  std::vector<::can_frame> out;
  RxFrame rx{};
  while (b.receive(rx, 0) == BusStatus::Ok) out.push_back(rx.frame);
  return out;
}

TEST(Gateway, ForwardsBothWaysAndNeverBackToTheSender) {
  Rig r("fwd");
  ASSERT_EQ(r.ctl->send(gateway_frame(0x10, 1)), BusStatus::Ok);
  ASSERT_EQ(r.plant->send(gateway_frame(0x20, 2)), BusStatus::Ok);
  EXPECT_EQ(r.gw.pump(0), 2u);
  auto at_plant = all(*r.plant);
  auto at_ctl = all(*r.ctl);
  ASSERT_EQ(at_plant.size(), 1u);
  ASSERT_EQ(at_ctl.size(), 1u);
  EXPECT_EQ(at_plant[0].can_id, 0x10u);
  EXPECT_EQ(at_ctl[0].can_id, 0x20u);
  EXPECT_EQ(at_plant[0].data[1], 0x5A);
  EXPECT_EQ(r.imp.counters().fwd[0], 1u);
  EXPECT_EQ(r.imp.counters().fwd[1], 1u);
}

TEST(Gateway, DelayedFrameArrivesOnlyWhenDue) {
  Rig r("delay");
  r.imp.add_rule([] { Rule x; std::string e; EXPECT_TRUE(parse_rule("delay id=0x10 ms=20", x, e)); return x; }());
  ASSERT_EQ(r.ctl->send(gateway_frame(0x10, 1)), BusStatus::Ok);
  EXPECT_EQ(r.gw.pump(100 * kGatewayMs), 0u);
  EXPECT_TRUE(all(*r.plant).empty());
  EXPECT_EQ(r.gw.pump(119 * kGatewayMs), 0u);
  EXPECT_EQ(r.gw.pump(120 * kGatewayMs), 1u);
  EXPECT_EQ(all(*r.plant).size(), 1u);
}

TEST(Gateway, ABurstLeavesAsOneBatchPerDirectionInOrderAndADelayedFrameWithItsOwnDueTime) {
  Rig r("burst");
  r.imp.add_rule([] { Rule x; std::string e; EXPECT_TRUE(parse_rule("delay id=0x13 ms=5", x, e)); return x; }());
  for (uint8_t k = 0; k < 6; ++k) ASSERT_EQ(r.ctl->send(gateway_frame(0x10 + k, k)), BusStatus::Ok);
  ASSERT_EQ(r.plant->send(gateway_frame(0x30, 9)), BusStatus::Ok);
  EXPECT_EQ(r.gw.pump(0), 6u);  // 5 towards the plant (0x13 held back), 1 back
  EXPECT_EQ(r.gw.counters().tx_batches[0], 1u);
  EXPECT_EQ(r.gw.counters().tx_batches[1], 1u);
  const auto at_plant = all(*r.plant);
  ASSERT_EQ(at_plant.size(), 5u);
  const uint32_t order[] = {0x10, 0x11, 0x12, 0x14, 0x15};
  for (std::size_t i = 0; i < 5; ++i) EXPECT_EQ(at_plant[i].can_id, order[i]);
  EXPECT_EQ(all(*r.ctl).size(), 1u);
  EXPECT_EQ(r.gw.pump(5 * kGatewayMs), 1u);
  const auto later = all(*r.plant);
  ASSERT_EQ(later.size(), 1u);
  EXPECT_EQ(later[0].can_id, 0x13u);
  EXPECT_EQ(r.gw.counters().tx_batches[0], 2u);
}

// On the unix bus a burst is one datagram (one receive timestamp for all its frames), and the
// frames a stopped receiver refused reach it later, in order, with the times they were forwarded.
TEST(Gateway, OnTheUnixBusABurstIsOneDatagramAndAStoppedReceiverGetsEveryFrameLater) {
  test::TempBusDir d;
  auto ctl = test::open_unix(d, "gw-ctl"), port_a = test::open_unix(d, "gw-ctl");
  auto port_b = test::open_unix(d, "gw-plant"), plant = test::open_unix(d, "gw-plant");
  Impairer imp(3);
  Gateway gw(*port_a, *port_b, imp);
  const std::array<::can_frame, 3> burst{gateway_frame(0x21, 0), gateway_frame(0x22, 1), gateway_frame(0x23, 2)};
  std::array<BusStatus, 3> st{};
  ASSERT_EQ(ctl->send_batch(burst, st), 0u);
  ASSERT_EQ(gw.pump(0), 3u);
  std::array<RxFrame, 8> out{};
  std::size_t n = 0;
  plant->receive_batch(out, n, 1'000'000'000);
  ASSERT_EQ(n, 3u);
  EXPECT_EQ(out[0].timestamp_ns, out[2].timestamp_ns);
  EXPECT_EQ(out[2].frame.can_id, 0x23u);
  // The plant stops reading: more bursts than its queue and the gateway's buffer hold.
  const auto cap = static_cast<uint32_t>(test::unix_dgram_queue_capacity());
  uint32_t sent = 0;
  for (uint32_t k = 0; k < cap + 20; ++k) {
    std::array<::can_frame, 2> two{test::seq_frame(0x40, sent), test::seq_frame(0x40, sent + 1)};
    ASSERT_EQ(ctl->send_batch(two, std::span<BusStatus>(st.data(), 2)), 0u);
    sent += 2;
    gw.pump(0);
  }
  EXPECT_GT(port_b->retained(), 0u);
  EXPECT_EQ(port_b->counters().tx_peer_dropped, 0u);
  uint32_t got = 0;
  RxFrame rx{};
  while (got < sent) {
    gw.pump(0);  // the gateway's next call re-sends what the plant refused
    if (plant->receive(rx, 200'000'000) != BusStatus::Ok) break;
    ASSERT_EQ(test::seq_of(rx.frame), got);
    ++got;
  }
  EXPECT_EQ(got, sent);
  EXPECT_EQ(gw.counters().send_failed[0], 0u);
  EXPECT_EQ(port_b->retained(), 0u);
}

TEST(Gateway, PartitionStopsBothDirectionsAndRestoreResumes) {
  Rig r("cut");
  r.imp.set_cut(DirSel::Both, true, 0);
  ASSERT_EQ(r.ctl->send(gateway_frame(0x10, 1)), BusStatus::Ok);
  ASSERT_EQ(r.plant->send(gateway_frame(0x20, 2)), BusStatus::Ok);
  EXPECT_EQ(r.gw.pump(0), 0u);
  EXPECT_TRUE(all(*r.plant).empty());
  EXPECT_TRUE(all(*r.ctl).empty());
  EXPECT_EQ(r.imp.counters().dropped_cut, 2u);
  r.imp.set_cut(DirSel::Both, false, 1);
  ASSERT_EQ(r.ctl->send(gateway_frame(0x10, 3)), BusStatus::Ok);
  EXPECT_EQ(r.gw.pump(2), 1u);
  auto got = all(*r.plant);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].data[0], 3);
}

TEST(Gateway, ErrorFramesStayOnTheirBus) {
  Rig r("err");
  ::can_frame e{};
  e.can_id = CAN_ERR_FLAG | 0x40;  // CAN_ERR_BUSOFF
  e.len = 8;
  r.port_a->set_receive_error_frames(true);
  ASSERT_EQ(r.ctl->send(e), BusStatus::Ok);
  r.gw.pump(0);
  EXPECT_TRUE(all(*r.plant).empty());
  EXPECT_EQ(r.gw.counters().error_frames_not_forwarded, 1u);
}

}  // namespace
}  // namespace tether::can::gw

#include "can/codec/messages.hpp"

namespace tether::can::gw {
namespace {

TEST(Gateway, SensorTimeFramesDriveTheSimulationClock) {
  Rig r("simclock");
  Rule drop;
  std::string err;
  ASSERT_TRUE(parse_rule("drop id=0x110 from_s=10", drop, err));
  r.imp.add_rule(drop);
  E2ESenderState tx_time, tx_angle;
  auto sample = [&](uint16_t k, double t) {
    ::can_frame a{}, tf{};
    ASSERT_EQ(encode(SensorAngle{k, 0.5}, tx_angle, a), EncodeStatus::Ok);
    ASSERT_EQ(encode(SensorTime{k, t}, tx_time, tf), EncodeStatus::Ok);
    ASSERT_EQ(r.plant->send(a), BusStatus::Ok);
    ASSERT_EQ(r.plant->send(tf), BusStatus::Ok);
    r.gw.pump(0);
  };
  sample(9, 9.0);
  EXPECT_EQ(all(*r.ctl).size(), 2u);
  sample(10, 10.0);  // the sample at t = 10 passes whole: the clock moves after it
  EXPECT_EQ(all(*r.ctl).size(), 2u);
  sample(11, 11.0);  // from now on SensorAngle is dropped
  auto got = all(*r.ctl);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].can_id, 0x112u);
  EXPECT_DOUBLE_EQ(r.imp.sim_time_s(), 11.0);
}

TEST(Gateway, OneForgedFarFutureSensorTimeDoesNotMoveTheClockForGood) {
  Rig r("forged");
  Scheduled sch;
  std::string err;
  ASSERT_TRUE(parse_scheduled("3600 ab 210#0102", sch, err)) << err;
  r.imp.schedule(sch);
  E2ESenderState tx;
  auto time_frame = [&](uint16_t k, double t) {
    ::can_frame f{};
    EXPECT_EQ(encode(SensorTime{k, t}, tx, f), EncodeStatus::Ok);
    EXPECT_EQ(r.plant->send(f), BusStatus::Ok);
    r.gw.pump(0);
  };
  for (uint16_t k = 1; k <= 5; ++k) time_frame(k, 10.0 * k);
  EXPECT_DOUBLE_EQ(r.imp.sim_time_s(), 50.0);
  time_frame(6, 60000.0);  // CRC-valid, the next counter, 16 h ahead: a forgery
  EXPECT_DOUBLE_EQ(r.imp.sim_time_s(), 50.0);
  time_frame(6, 60.0);     // the genuine sample goes on
  time_frame(7, 70.0);
  EXPECT_DOUBLE_EQ(r.imp.sim_time_s(), 70.0);
  EXPECT_EQ(r.imp.counters().scheduled_sent, 0u);  // the frame for t = 3600 s is still pending
  EXPECT_EQ(r.imp.scheduled_pending(), 1u);
}

}  // namespace
}  // namespace tether::can::gw
