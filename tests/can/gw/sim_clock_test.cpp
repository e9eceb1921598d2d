#include "can/gw/sim_clock.hpp"

#include <gtest/gtest.h>

#include "can/codec/messages.hpp"

namespace tether::can::gw {
namespace {

::can_frame sensor_time(double t_s, E2ESenderState& tx, uint16_t k = 0) {
  ::can_frame f{};
  EXPECT_EQ(encode(SensorTime{k, t_s}, tx, f), EncodeStatus::Ok);
  return f;
}

TEST(SimClock, UnknownUntilTheFirstValidSensorTime) {
  SimClock c;
  EXPECT_FALSE(c.sim_time_s());
  EXPECT_EQ(format_sim_time(c.sim_time_s()), "unknown");
  E2ESenderState tx;
  EXPECT_EQ(c.observe(sensor_time(10000.0, tx)), SimClock::Seen::Newer);
  ASSERT_TRUE(c.sim_time_s());
  EXPECT_DOUBLE_EQ(*c.sim_time_s(), 10000.0);
  EXPECT_EQ(format_sim_time(c.sim_time_s()), "10000.000");
}

TEST(SimClock, NewerSampleMovesItOlderDoesNotMoveItBack) {
  SimClock c;
  E2ESenderState tx;
  EXPECT_EQ(c.observe(sensor_time(1234.567, tx)), SimClock::Seen::Newer);
  EXPECT_EQ(c.observe(sensor_time(1244.567, tx)), SimClock::Seen::Newer);
  EXPECT_EQ(format_sim_time(c.sim_time_s()), "1244.567");
  // A replayed (older) sample and the same sample again: accepted, time unchanged.
  EXPECT_EQ(c.observe(sensor_time(1000.0, tx)), SimClock::Seen::NotNewer);
  EXPECT_EQ(c.observe(sensor_time(1244.567, tx)), SimClock::Seen::NotNewer);
  EXPECT_EQ(format_sim_time(c.sim_time_s()), "1244.567");
  EXPECT_EQ(c.accepted(), 4u);
  EXPECT_EQ(c.rejected(), 0u);
}

TEST(SimClock, RepeatedAliveCounterStillCounts) {
  // A fresh receiver state per frame (as the gateway): a tool that joined late, or the same
  // frame sent twice, still learns the time.
  SimClock c;
  E2ESenderState tx;
  const ::can_frame f = sensor_time(50.0, tx);
  EXPECT_EQ(c.observe(f), SimClock::Seen::Newer);
  E2ESenderState tx2;
  EXPECT_EQ(c.observe(sensor_time(60.0, tx2)), SimClock::Seen::Newer);  // same counter as f
  EXPECT_EQ(format_sim_time(c.sim_time_s()), "60.000");
}

TEST(SimClock, CorruptCrcDoesNotMoveIt) {
  SimClock c;
  E2ESenderState tx;
  ASSERT_EQ(c.observe(sensor_time(100.0, tx)), SimClock::Seen::Newer);
  ::can_frame bad = sensor_time(200.0, tx);
  bad.data[0] ^= 0x01;  // CRC byte
  EXPECT_EQ(c.observe(bad), SimClock::Seen::Rejected);
  ::can_frame bad_payload = sensor_time(300.0, tx);
  bad_payload.data[6] ^= 0x10;  // a payload bit (the time's bits), CRC left as it was
  EXPECT_EQ(c.observe(bad_payload), SimClock::Seen::Rejected);
  EXPECT_EQ(format_sim_time(c.sim_time_s()), "100.000");
  EXPECT_EQ(c.rejected(), 2u);
}

TEST(SimClock, CorruptFirstFrameLeavesItUnknown) {
  SimClock c;
  E2ESenderState tx;
  ::can_frame bad = sensor_time(200.0, tx);
  bad.data[0] ^= 0x80;
  EXPECT_EQ(c.observe(bad), SimClock::Seen::Rejected);
  EXPECT_FALSE(c.sim_time_s());
}

TEST(SimClock, WrongLengthExtendedAndOtherFramesIgnored) {
  SimClock c;
  E2ESenderState tx;
  ::can_frame short_frame = sensor_time(100.0, tx);
  short_frame.len = 7;
  EXPECT_EQ(c.observe(short_frame), SimClock::Seen::Rejected);
  ::can_frame eff = sensor_time(100.0, tx);
  eff.can_id |= CAN_EFF_FLAG;
  EXPECT_EQ(c.observe(eff), SimClock::Seen::Rejected);
  ::can_frame angle{};
  E2ESenderState atx;
  ASSERT_EQ(encode(SensorAngle{1, 0.5}, atx, angle), EncodeStatus::Ok);
  EXPECT_EQ(c.observe(angle), SimClock::Seen::Other);
  EXPECT_FALSE(c.sim_time_s());
  EXPECT_EQ(c.accepted(), 0u);
}

TEST(SimClock, ThreeDecimals) {
  EXPECT_EQ(format_sim_time(0.0), "0.000");
  EXPECT_EQ(format_sim_time(0.001), "0.001");
  EXPECT_EQ(format_sim_time(68719476.735), "68719476.735");
}

TEST(SimClock, FarFutureForgeryAmongGenuineSamplesIsIgnored) {
  SimClock c;
  E2ESenderState tx;
  for (uint16_t k = 100; k < 105; ++k) ASSERT_EQ(c.observe(sensor_time(k * 1.0, tx, k)), SimClock::Seen::Newer);
  EXPECT_EQ(format_sim_time(c.sim_time_s()), "104.000");
  c.observe(sensor_time(5.0e7, tx, 105));  // the next counter, a time 580 days on
  EXPECT_EQ(format_sim_time(c.sim_time_s()), "104.000");
  EXPECT_EQ(c.observe(sensor_time(105.0, tx, 105)), SimClock::Seen::Newer);
  EXPECT_EQ(c.observe(sensor_time(106.0, tx, 106)), SimClock::Seen::Newer);
  EXPECT_EQ(format_sim_time(c.sim_time_s()), "106.000");
}

TEST(SimClock, JumpWithinThirtyPeriodsIsTakenAtOnce) {
  SimClock c;
  E2ESenderState tx;
  c.observe(sensor_time(10.0, tx, 10));
  c.observe(sensor_time(11.0, tx, 11));  // period 1 s learned
  EXPECT_EQ(c.observe(sensor_time(41.0, tx, 41)), SimClock::Seen::Newer);  // 30 samples lost
  EXPECT_EQ(format_sim_time(c.sim_time_s()), "41.000");
}

TEST(SimClock, GenuineJumpIsTakenOnceTheNextSampleConfirmsIt) {
  // E.g. a receive queue that overflowed for minutes: the stream goes on from the new time.
  SimClock c;
  E2ESenderState tx;
  c.observe(sensor_time(10.0, tx, 10));
  c.observe(sensor_time(11.0, tx, 11));
  EXPECT_EQ(c.observe(sensor_time(500.0, tx, 500)), SimClock::Seen::Suspect);
  EXPECT_EQ(format_sim_time(c.sim_time_s()), "11.000");
  EXPECT_EQ(c.observe(sensor_time(501.0, tx, 501)), SimClock::Seen::Newer);
  EXPECT_EQ(format_sim_time(c.sim_time_s()), "501.000");
  EXPECT_EQ(c.suspect(), 1u);
}

TEST(SimClock, RepeatedForgeriesWithoutConsistentSuccessorNeverMoveIt) {
  SimClock c;
  E2ESenderState tx;
  c.observe(sensor_time(1.0, tx, 1));
  c.observe(sensor_time(2.0, tx, 2));
  for (uint16_t k = 3; k < 40; ++k) {
    c.observe(sensor_time(1.0e6 * k, tx, k));  // each forgery far beyond the last one
    c.observe(sensor_time(k * 1.0, tx, k));    // the genuine sample
  }
  EXPECT_EQ(format_sim_time(c.sim_time_s()), "39.000");
}

}  // namespace
}  // namespace tether::can::gw
