#include "can/gw/gateway.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <string>

#include "can/bus/bus.hpp"

namespace tether::can::gw {
namespace {

constexpr int64_t kMs = 1'000'000;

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

::can_frame frame(uint32_t id, uint8_t tag) {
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
  ASSERT_EQ(r.ctl->send(frame(0x10, 1)), BusStatus::Ok);
  ASSERT_EQ(r.plant->send(frame(0x20, 2)), BusStatus::Ok);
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
  ASSERT_EQ(r.ctl->send(frame(0x10, 1)), BusStatus::Ok);
  EXPECT_EQ(r.gw.pump(100 * kMs), 0u);
  EXPECT_TRUE(all(*r.plant).empty());
  EXPECT_EQ(r.gw.pump(119 * kMs), 0u);
  EXPECT_EQ(r.gw.pump(120 * kMs), 1u);
  EXPECT_EQ(all(*r.plant).size(), 1u);
}

TEST(Gateway, PartitionStopsBothDirectionsAndRestoreResumes) {
  Rig r("cut");
  r.imp.set_cut(DirSel::Both, true, 0);
  ASSERT_EQ(r.ctl->send(frame(0x10, 1)), BusStatus::Ok);
  ASSERT_EQ(r.plant->send(frame(0x20, 2)), BusStatus::Ok);
  EXPECT_EQ(r.gw.pump(0), 0u);
  EXPECT_TRUE(all(*r.plant).empty());
  EXPECT_TRUE(all(*r.ctl).empty());
  EXPECT_EQ(r.imp.counters().dropped_cut, 2u);
  r.imp.set_cut(DirSel::Both, false, 1);
  ASSERT_EQ(r.ctl->send(frame(0x10, 3)), BusStatus::Ok);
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
