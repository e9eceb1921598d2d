// Seeded random frames through every decoder: only statuses, never a crash; valid frames mutated
// at random are rejected or, when accepted, decode to in-range values.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "can/codec/endpoint.hpp"
#include "can/codec/signal_codec.hpp"

namespace tether::can {
namespace {

::can_frame random_frame(std::mt19937_64& rng) {
  ::can_frame f{};
  const uint64_t r = rng();
  const int kind = static_cast<int>(r % 4);
  if (kind == 0) {
    f.can_id = kCatalogue[(r >> 8) % kFrameCount].can_id;  // known id
  } else if (kind == 1) {
    f.can_id = static_cast<canid_t>((r >> 8) & CAN_SFF_MASK);
  } else {
    f.can_id = static_cast<canid_t>(r >> 16);  // any flags, any id
  }
  f.len = static_cast<uint8_t>((r >> 48) % 3 == 0 ? (r >> 52) % 16 : 8);
  const uint64_t d = rng();
  for (int i = 0; i < 8; ++i) f.data[i] = static_cast<uint8_t>(d >> (8 * i));
  return f;
}

template <class M> DecodeStatus typed(const ::can_frame& f, E2EReceiverState& rx) {
  M m{};
  return decode(f, rx, m);
}

TEST(RandomFrames, HundredThousandRandomFramesYieldOnlyStatuses) {
  std::mt19937_64 rng(20260101);
  Receiver rx;
  std::array<E2EReceiverState, 14> typed_rx{};
  constexpr int kFrames = 100000;
  std::array<uint64_t, kDecodeStatusCount> typed_counts{};
  for (int i = 0; i < kFrames; ++i) {
    const ::can_frame f = random_frame(rng);
    AnyMessage m;
    const DecodeStatus st = rx.receive(f, m);
    ASSERT_LT(static_cast<std::size_t>(st), kDecodeStatusCount);
    if (accepted(st)) {
      ASSERT_FALSE(std::holds_alternative<std::monostate>(m));
    }
    const DecodeStatus ts[] = {
        typed<ResistorSetpoint>(f, typed_rx[0]),   typed<SensorAngle>(f, typed_rx[1]),
        typed<SensorRate>(f, typed_rx[2]),         typed<SensorTime>(f, typed_rx[3]),
        typed<SimStep>(f, typed_rx[4]),            typed<OperatorCommand>(f, typed_rx[5]),
        typed<FaultInject>(f, typed_rx[6]),        typed<ControllerStatus>(f, typed_rx[7]),
        typed<ControllerResistance>(f, typed_rx[8]), typed<ControllerLoop>(f, typed_rx[9]),
        typed<PlantElectrical>(f, typed_rx[10]),   typed<PlantActuator>(f, typed_rx[11]),
        typed<Heartbeat>(f, typed_rx[12]),         typed<ConfigDigest>(f, typed_rx[13])};
    for (DecodeStatus t : ts) {
      ASSERT_LT(static_cast<std::size_t>(t), kDecodeStatusCount);
      ++typed_counts[static_cast<std::size_t>(t)];
    }
  }
  const RxCounters& c = rx.counters();
  EXPECT_EQ(c.total(), static_cast<uint64_t>(kFrames));
  // Random bytes: the frame mix must exercise the main rejection paths.
  EXPECT_GT(c.count(DecodeStatus::UnknownId), 0u);
  EXPECT_GT(c.count(DecodeStatus::NotClassic), 0u);
  EXPECT_GT(c.count(DecodeStatus::WrongLength), 0u);
  EXPECT_GT(c.count(DecodeStatus::WrongCrc), 0u);
  EXPECT_GT(typed_counts[static_cast<std::size_t>(DecodeStatus::WrongId)], 0u);
  // A random CRC byte matches about 1 in 256: some known-id 8-byte frames get through E2E.
  EXPECT_GT(c.accepted_total() + c.count(DecodeStatus::OutOfRange) + c.count(DecodeStatus::Repeated) +
                c.count(DecodeStatus::WrongSequence),
            0u);
}

TEST(RandomFrames, MutatedValidFramesAreRejectedOrDecodeInRange) {
  std::mt19937_64 rng(77);
  Sender tx;
  Receiver rx;
  uint64_t accepted_mutants = 0, rejected = 0;
  for (int i = 0; i < 20000; ++i) {
    const FrameSpec& spec = kCatalogue[rng() % kFrameCount];
    std::vector<double> v;
    for (const auto& s : spec.signals) v.push_back(std::uniform_real_distribution<double>(s.min, s.max)(rng));
    ::can_frame f{};
    ASSERT_EQ(pack_frame(spec, v, tx.e2e_state(spec.key), f), EncodeStatus::Ok);
    const int flips = 1 + static_cast<int>(rng() % 3);
    for (int k = 0; k < flips; ++k) f.data[rng() % 8] ^= static_cast<uint8_t>(1u << (rng() % 8));
    AnyMessage m;
    const DecodeStatus st = rx.receive(f, m);
    if (!accepted(st)) {
      ++rejected;
      continue;
    }
    ++accepted_mutants;  // CRC collision: the values still obey the table
    std::vector<double> out(spec.signals.size());
    E2EReceiverState fresh;
    ASSERT_TRUE(accepted(unpack_frame(spec, f, fresh, out)));
    for (std::size_t j = 0; j < out.size(); ++j) {
      EXPECT_GE(out[j], spec.signals[j].min - spec.signals[j].factor);
      EXPECT_LE(out[j], spec.signals[j].max + spec.signals[j].factor);
    }
  }
  // 1-3 flipped bits: the CRC-8 catches all single and double errors, nearly all triple ones.
  EXPECT_GT(rejected, 19000u);
  EXPECT_EQ(rejected + accepted_mutants, 20000u);
}

}  // namespace
}  // namespace tether::can
