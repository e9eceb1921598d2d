// Every malformed frame is rejected with its reason and counted; nothing is written on reject.
#include <gtest/gtest.h>

#include <cmath>

#include "can/codec/endpoint.hpp"
#include "can/codec/signal_codec.hpp"

namespace tether::can {
namespace {

::can_frame valid_frame(FrameId id, E2ESenderState& tx) {
  const FrameSpec& f = frame_spec(id);
  std::vector<double> v;
  for (const auto& s : f.signals) v.push_back(s.min);
  ::can_frame fr{};
  EXPECT_EQ(pack_frame(f, v, tx, fr), EncodeStatus::Ok);
  return fr;
}

// Re-seals a payload that was altered on purpose so that only the intended check fails.
void reseal(FrameId id, ::can_frame& fr) {
  fr.data[0] = e2e_crc(frame_spec(id).data_id, std::span<const uint8_t>(fr.data, fr.len));
}

TEST(DecodeRejection, EveryWrongLengthOfEveryFrameIsWrongLengthAndCounted) {
  Receiver rx;
  uint64_t expected = 0;
  for (const auto& spec : kCatalogue) {
    E2ESenderState tx;
    for (uint8_t len = 0; len <= 15; ++len) {
      if (len == spec.dlc) continue;
      ::can_frame fr = valid_frame(spec.key, tx);
      fr.len = len;
      AnyMessage m;
      FrameId which{};
      EXPECT_EQ(rx.receive(fr, m, &which), DecodeStatus::WrongLength) << spec.name << " len " << int(len);
      EXPECT_TRUE(std::holds_alternative<std::monostate>(m));
      EXPECT_EQ(which, spec.key);
      ++expected;
    }
  }
  EXPECT_EQ(rx.counters().count(DecodeStatus::WrongLength), expected);
  EXPECT_EQ(rx.counters().accepted_total(), 0u);
}

TEST(DecodeRejection, UnknownIdentifiersAreCounted) {
  Receiver rx;
  uint64_t unknown = 0;
  for (uint32_t id = 0; id <= 0x7FF; ++id) {
    ::can_frame fr{};
    fr.can_id = id;
    fr.len = 8;
    AnyMessage m;
    const DecodeStatus st = rx.receive(fr, m);
    if (find_frame(id) == nullptr) {
      EXPECT_EQ(st, DecodeStatus::UnknownId) << id;
      ++unknown;
    } else {
      EXPECT_EQ(st, DecodeStatus::WrongCrc) << id;  // all-zero payload
    }
  }
  EXPECT_EQ(rx.counters().count(DecodeStatus::UnknownId), unknown);
  EXPECT_EQ(unknown, 0x800u - kFrameCount);
}

TEST(DecodeRejection, ExtendedRemoteAndErrorFramesAreNotClassic) {
  Receiver rx;
  E2ESenderState tx;
  for (canid_t flag : {CAN_EFF_FLAG, CAN_RTR_FLAG, CAN_ERR_FLAG}) {
    ::can_frame fr = valid_frame(FrameId::ResistorSetpoint, tx);
    fr.can_id |= flag;
    AnyMessage m;
    EXPECT_EQ(rx.receive(fr, m), DecodeStatus::NotClassic);
    ResistorSetpoint sp{};
    E2EReceiverState st;
    EXPECT_EQ(decode(fr, st, sp), DecodeStatus::NotClassic);
  }
  EXPECT_EQ(rx.counters().count(DecodeStatus::NotClassic), 3u);
}

TEST(DecodeRejection, TypedDecoderGivenAnotherFramesIdSaysWrongId) {
  E2ESenderState tx;
  E2EReceiverState rx;
  const ::can_frame fr = valid_frame(FrameId::SensorAngle, tx);
  SensorRate r{};
  EXPECT_EQ(decode(fr, rx, r), DecodeStatus::WrongId);
  Heartbeat hb{};
  EXPECT_EQ(decode(fr, rx, hb), DecodeStatus::WrongId);
  ::can_frame unknown = fr;
  unknown.can_id = 0x555;
  EXPECT_EQ(decode(unknown, rx, r), DecodeStatus::UnknownId);
  EXPECT_EQ(decode(unknown, rx, hb), DecodeStatus::UnknownId);
}

TEST(DecodeRejection, CorruptedPayloadIsWrongCrcAndLeavesTheMessageUntouched) {
  E2ESenderState tx;
  E2EReceiverState rx;
  ::can_frame fr{};
  ASSERT_EQ(encode(ResistorSetpoint{false, 545.38, 1}, tx, fr), EncodeStatus::Ok);
  fr.data[3] ^= 0x04;
  ResistorSetpoint out{true, -1.0, 99};
  EXPECT_EQ(decode(fr, rx, out), DecodeStatus::WrongCrc);
  EXPECT_TRUE(out.open_circuit);
  EXPECT_EQ(out.res_u_ohm, -1.0);
}

TEST(DecodeRejection, RawValueOutsideTheSignalRangeIsOutOfRange) {
  // res_u raw = 2^27 - 1 mOhm = 134217.727 Ohm > 100000 with a valid CRC.
  E2ESenderState tx;
  ::can_frame fr = valid_frame(FrameId::ResistorSetpoint, tx);
  std::span<uint8_t, 8> d(fr.data, 8);
  set_bits(d, 16, 27, (1u << 27) - 1);
  reseal(FrameId::ResistorSetpoint, fr);
  Receiver rx;
  AnyMessage m;
  EXPECT_EQ(rx.receive(fr, m), DecodeStatus::OutOfRange);
  EXPECT_TRUE(std::holds_alternative<std::monostate>(m));
  EXPECT_EQ(rx.counters().count(DecodeStatus::OutOfRange), 1u);
  EXPECT_EQ(rx.counters().rejected_by_frame[static_cast<std::size_t>(FrameId::ResistorSetpoint)], 1u);
}

TEST(DecodeRejection, ThetaBeyondPiAndNonFiniteFloatAreOutOfRange) {
  E2ESenderState tx;
  ::can_frame fr = valid_frame(FrameId::SensorAngle, tx);
  std::span<uint8_t, 8> d(fr.data, 8);
  set_bits(d, 32, 26, 32000000);  // 3.2 rad > pi, positive in 26-bit two's complement
  reseal(FrameId::SensorAngle, fr);
  E2EReceiverState rx;
  SensorAngle a{};
  EXPECT_EQ(decode(fr, rx, a), DecodeStatus::OutOfRange);

  E2ESenderState tx_fi;
  ::can_frame fi = valid_frame(FrameId::FaultInject, tx_fi);
  std::span<uint8_t, 8> fd(fi.data, 8);
  set_bits(fd, 24, 32, 0x7FC00000u);  // float NaN
  reseal(FrameId::FaultInject, fi);
  E2EReceiverState rx2;
  FaultInject f{};
  EXPECT_EQ(decode(fi, rx2, f), DecodeStatus::OutOfRange);
  set_bits(fd, 24, 32, 0x7F800000u);  // +inf
  fi.data[1] = static_cast<uint8_t>((fi.data[1] & 0xF0) | ((fi.data[1] + 1) & 0x0F));  // next counter
  reseal(FrameId::FaultInject, fi);
  EXPECT_EQ(decode(fi, rx2, f), DecodeStatus::OutOfRange);
}

TEST(DecodeRejection, ReceiverReportsEveryE2EOutcomeAndCountsTimeouts) {
  Sender tx;
  Receiver rx;
  ::can_frame fr{};
  AnyMessage m;
  tx.encode(SensorAngle{1, 0.1}, fr);
  EXPECT_EQ(rx.receive(fr, m), DecodeStatus::OkInitial);
  EXPECT_EQ(std::get<SensorAngle>(m).sample_counter, 1);
  EXPECT_EQ(rx.receive(fr, m), DecodeStatus::Repeated);
  tx.encode(SensorAngle{2, 0.1}, fr);
  EXPECT_EQ(rx.receive(fr, m), DecodeStatus::Ok);
  tx.encode(SensorAngle{3, 0.1}, fr);
  tx.encode(SensorAngle{4, 0.1}, fr);
  EXPECT_EQ(rx.receive(fr, m), DecodeStatus::OkSomeLost);
  for (int i = 0; i < 5; ++i) tx.encode(SensorAngle{5, 0.1}, fr);
  EXPECT_EQ(rx.receive(fr, m), DecodeStatus::WrongSequence);
  fr.data[7] ^= 1;
  EXPECT_EQ(rx.receive(fr, m), DecodeStatus::WrongCrc);
  EXPECT_EQ(rx.timeout(FrameId::SensorAngle), E2EStatus::Timeout);
  tx.encode(SensorAngle{9, 0.1}, fr);
  EXPECT_EQ(rx.receive(fr, m), DecodeStatus::OkInitial);
  const RxCounters& c = rx.counters();
  EXPECT_EQ(c.count(DecodeStatus::OkInitial), 2u);
  EXPECT_EQ(c.count(DecodeStatus::Repeated), 1u);
  EXPECT_EQ(c.count(DecodeStatus::Ok), 1u);
  EXPECT_EQ(c.count(DecodeStatus::OkSomeLost), 1u);
  EXPECT_EQ(c.count(DecodeStatus::WrongSequence), 1u);
  EXPECT_EQ(c.count(DecodeStatus::WrongCrc), 1u);
  EXPECT_EQ(c.timeouts_total(), 1u);
  EXPECT_EQ(c.total(), 7u);
  EXPECT_EQ(c.rejected_total(), 3u);
}

TEST(DecodeRejection, StatusesHaveNames) {
  for (std::size_t i = 0; i < kDecodeStatusCount; ++i)
    EXPECT_NE(to_string(static_cast<DecodeStatus>(i)), "?") << i;
}

}  // namespace
}  // namespace tether::can

namespace tether::can {
namespace {

// OperatorLaw: a law value the controller does not have is refused by the codec (counted), so it
// never reaches Controller::request.
TEST(DecodeRejection, OperatorLawWithAnUndefinedLawIsOutOfRangeAndCounted) {
  Receiver rx;
  for (uint64_t law = 2; law < 16; ++law) {
    E2ESenderState tx;
    ::can_frame fr = valid_frame(FrameId::OperatorLaw, tx);
    std::span<uint8_t, 8> d(fr.data, 8);
    set_bits(d, 12, 4, law);
    reseal(FrameId::OperatorLaw, fr);
    rx.timeout(FrameId::OperatorLaw);  // each frame from a fresh sender
    AnyMessage m;
    EXPECT_EQ(rx.receive(fr, m), DecodeStatus::OutOfRange) << "law " << law;
    EXPECT_TRUE(std::holds_alternative<std::monostate>(m));
  }
  EXPECT_EQ(rx.counters().rejected_by_frame[static_cast<std::size_t>(FrameId::OperatorLaw)], 14u);
  E2ESenderState tx;
  ::can_frame ok = valid_frame(FrameId::OperatorLaw, tx);
  OperatorLaw l;
  E2EReceiverState st;
  EXPECT_TRUE(accepted(decode(ok, st, l)));
}

TEST(DecodeRejection, OperatorLawAndControllerEstimateOfAWrongLengthOrCrcAreRejected) {
  for (FrameId id : {FrameId::OperatorLaw, FrameId::ControllerEstimate}) {
    for (uint8_t len : {uint8_t{0}, uint8_t{1}, uint8_t{7}}) {
      E2ESenderState tx;
      ::can_frame fr = valid_frame(id, tx);
      fr.len = len;
      Receiver rx;
      AnyMessage m;
      EXPECT_EQ(rx.receive(fr, m), DecodeStatus::WrongLength) << frame_spec(id).name << " len " << int(len);
    }
    E2ESenderState tx;
    ::can_frame fr = valid_frame(id, tx);
    fr.data[5] ^= 0x10;
    Receiver rx;
    AnyMessage m;
    EXPECT_EQ(rx.receive(fr, m), DecodeStatus::WrongCrc) << frame_spec(id).name;
  }
}

TEST(DecodeRejection, ControllerEstimateRawValuesOutsideTheirRangesAreOutOfRange) {
  struct Case { unsigned start, bits; uint64_t raw; const char* what; };
  for (const Case c : {Case{14, 20, 320000, "theta_hat 3.2 rad > pi"}, Case{43, 11, 1024, "bias -0.512 rad"},
                       Case{54, 10, 1001, "res_i 500.5 Ohm"}}) {
    E2ESenderState tx;
    ::can_frame fr = valid_frame(FrameId::ControllerEstimate, tx);
    std::span<uint8_t, 8> d(fr.data, 8);
    set_bits(d, c.start, c.bits, c.raw);
    reseal(FrameId::ControllerEstimate, fr);
    E2EReceiverState rx;
    ControllerEstimate e{EstimatorMode::Coasting, 1.0, 0.01, 0.0, 40.0};
    EXPECT_EQ(decode(fr, rx, e), DecodeStatus::OutOfRange) << c.what;
    EXPECT_EQ(e.state, EstimatorMode::Coasting) << "untouched on reject";
    EXPECT_EQ(e.theta_hat_rad, 1.0);
  }
}

}  // namespace
}  // namespace tether::can
