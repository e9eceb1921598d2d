#include "can/gw/spoof.hpp"

#include <gtest/gtest.h>
#include <cstring>

#include "can/codec/messages.hpp"

namespace tether::can::gw {
namespace {

// A genuine stream of SensorAngle frames, then forged ones: the receiver's E2E check must
// reject each forgery with the status the fault scripts document.
struct Stream {
  E2ESenderState tx;
  E2EReceiverState rx;
  ::can_frame next(uint16_t k) {
    SensorAngle m{k, 0.1 * k};
    ::can_frame f{};
    EXPECT_EQ(encode(m, tx, f), EncodeStatus::Ok);
    return f;
  }
  DecodeStatus check(const ::can_frame& f) {
    SensorAngle m{};
    return decode(f, rx, m);
  }
};

TEST(Spoof, UnchangedRewriteIsStillAcceptedByTheReceiver) {
  Stream s;
  ASSERT_TRUE(accepted(s.check(s.next(0))));
  ::can_frame f = s.next(1);
  uint16_t id = 0;
  ASSERT_TRUE(catalogue_data_id(f.can_id, id));
  ASSERT_TRUE(rewrite_e2e(f, 0, id));
  EXPECT_EQ(s.check(f), DecodeStatus::Ok);
}

TEST(Spoof, CounterJumpIsAWrongSequence) {
  Stream s;
  ASSERT_TRUE(accepted(s.check(s.next(0))));
  ::can_frame f = s.next(1);
  uint16_t id = 0;
  ASSERT_TRUE(catalogue_data_id(f.can_id, id));
  ASSERT_TRUE(rewrite_e2e(f, 7, id));
  EXPECT_EQ(s.check(f), DecodeStatus::WrongSequence);
}

TEST(Spoof, ReplayedCounterIsRepeated) {
  Stream s;
  ::can_frame first = s.next(0);
  ASSERT_TRUE(accepted(s.check(first)));
  EXPECT_EQ(s.check(first), DecodeStatus::Repeated);
}

TEST(Spoof, AnotherMessagesDataIdFailsTheCrc) {
  Stream s;
  ASSERT_TRUE(accepted(s.check(s.next(0))));
  ::can_frame f = s.next(1);
  uint16_t rate_id = 0;
  ASSERT_TRUE(catalogue_data_id(0x111, rate_id));
  ASSERT_TRUE(rewrite_e2e(f, 0, rate_id));
  EXPECT_EQ(s.check(f), DecodeStatus::WrongCrc);
}

TEST(Spoof, EveryGatewaySingleBitFlipIsCaughtByTheCrc) {
  // The gateway's flip rule flips payload bits; CRC-8 (poly 0x1D) detects every single-bit
  // error, so each of the 64 positions must be rejected as WRONG_CRC.
  for (int bit = 0; bit < 64; ++bit) {
    Stream s;
    ASSERT_TRUE(accepted(s.check(s.next(0))));
    ::can_frame f = s.next(1);
    f.data[bit / 8] = static_cast<uint8_t>(f.data[bit / 8] ^ (1u << (bit % 8)));
    EXPECT_EQ(s.check(f), DecodeStatus::WrongCrc) << "bit " << bit;
  }
}

TEST(Spoof, NonE2eOrUnknownIdsAreRefused) {
  uint16_t id = 0;
  EXPECT_FALSE(catalogue_data_id(0x555, id));
  EXPECT_FALSE(catalogue_data_id(0x110 | CAN_EFF_FLAG, id));
  ::can_frame f{};
  f.len = 1;
  EXPECT_FALSE(rewrite_e2e(f, 1, 0xE110));
}

}  // namespace
}  // namespace tether::can::gw

namespace tether::can::gw {
namespace {

TEST(SpoofPayload, ForgedSetpointPlusOneWinsAndTheGenuineNextLooksRepeated) {
  E2ESenderState tx;
  E2EReceiverState rx;
  ::can_frame genuine{};
  ASSERT_EQ(encode(ResistorSetpoint{false, 150.0, 7}, tx, genuine), EncodeStatus::Ok);
  ResistorSetpoint got{};
  ASSERT_TRUE(accepted(decode(genuine, rx, got)));
  ::can_frame forged = genuine;
  ASSERT_TRUE(forge_setpoint(forged, false, 0.0));
  ASSERT_TRUE(rewrite_e2e(forged, 1, 0xE100));
  ASSERT_EQ(decode(forged, rx, got), DecodeStatus::Ok);
  EXPECT_EQ(got.res_u_ohm, 0.0);
  EXPECT_FALSE(got.open_circuit);
  EXPECT_EQ(got.sample_counter, 7);
  ::can_frame next{};
  ASSERT_EQ(encode(ResistorSetpoint{false, 150.0, 8}, tx, next), EncodeStatus::Ok);
  EXPECT_EQ(decode(next, rx, got), DecodeStatus::Repeated);
}

TEST(SpoofPayload, ForgedOpenCircuitDecodesAsOpen) {
  E2ESenderState tx;
  ::can_frame f{};
  ASSERT_EQ(encode(ResistorSetpoint{false, 150.0, 3}, tx, f), EncodeStatus::Ok);
  ASSERT_TRUE(forge_setpoint(f, true, 0.0));
  E2EReceiverState rx;
  ResistorSetpoint got{};
  ASSERT_TRUE(accepted(decode(f, rx, got)));
  EXPECT_TRUE(got.open_circuit);
}

TEST(SpoofPayload, ForgedSensorTimeKeepsTheAliveCounterAndIsTheNextSamplesTime) {
  E2ESenderState tx;
  ::can_frame f{};
  ASSERT_EQ(encode(SensorTime{42, 10000.0}, tx, f), EncodeStatus::Ok);
  const int counter = f.data[1] & 0x0F;
  ASSERT_TRUE(forge_sensor_time(f, 6.0e7, 1));
  EXPECT_EQ(f.data[1] & 0x0F, counter);
  E2EReceiverState rx;
  SensorTime got{};
  ASSERT_TRUE(accepted(decode(f, rx, got)));
  EXPECT_EQ(got.sample_counter, 43);
  EXPECT_DOUBLE_EQ(got.sim_time_s, 6.0e7);
}

TEST(SpoofPayload, WrongFrameOrOutOfRangeValueLeavesTheFrameUnchanged) {
  E2ESenderState tx;
  ::can_frame f{};
  ASSERT_EQ(encode(SensorTime{1, 5.0}, tx, f), EncodeStatus::Ok);
  const ::can_frame before = f;
  EXPECT_FALSE(forge_setpoint(f, false, 10.0));
  EXPECT_FALSE(forge_sensor_time(f, 1e9, 1));  // beyond the signal's range: encode clamps, refused
  EXPECT_EQ(0, std::memcmp(&f, &before, sizeof f));
}

}  // namespace
}  // namespace tether::can::gw
