// CRC-8 SAE J1850 check values and every result of the E2E receiver check.
#include <gtest/gtest.h>

#include <array>
#include <string_view>

#include "can/codec/e2e.hpp"

namespace tether::can {
namespace {

TEST(Crc8SaeJ1850, MatchesTheAutosarCheckValues) {
  constexpr std::string_view s = "123456789";
  const std::array<uint8_t, 9> digits{'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  ASSERT_EQ(s.size(), digits.size());
  EXPECT_EQ(crc8_sae_j1850(digits), 0x4B);
  EXPECT_EQ(crc8_sae_j1850(std::array<uint8_t, 4>{0, 0, 0, 0}), 0x59);
  EXPECT_EQ(crc8_sae_j1850(std::array<uint8_t, 3>{0xF2, 0x01, 0x83}), 0x37);
  // further AUTOSAR SWS CRC Library check values
  EXPECT_EQ(crc8_sae_j1850(std::array<uint8_t, 4>{0x0F, 0xAA, 0x00, 0x55}), 0x79);
  EXPECT_EQ(crc8_sae_j1850(std::array<uint8_t, 4>{0x00, 0xFF, 0x55, 0x11}), 0xB8);
  EXPECT_EQ(crc8_sae_j1850(std::array<uint8_t, 9>{0x33, 0x22, 0x55, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF}), 0xCB);
  EXPECT_EQ(crc8_sae_j1850(std::array<uint8_t, 3>{0x92, 0x6B, 0x55}), 0x8C);
  EXPECT_EQ(crc8_sae_j1850(std::array<uint8_t, 4>{0xFF, 0xFF, 0xFF, 0xFF}), 0x74);
}

TEST(Crc8SaeJ1850, IncrementalUpdateEqualsOneShot) {
  const std::array<uint8_t, 9> d{'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  const uint8_t a = crc8_j1850_update(0xFF, std::span(d).first(4));
  EXPECT_EQ(static_cast<uint8_t>(crc8_j1850_update(a, std::span(d).subspan(4)) ^ 0xFF), 0x4B);
}

TEST(E2E, CrcCoversBothDataIdBytesThenPayloadWithoutTheCrcByte) {
  std::array<uint8_t, 8> d{0, 0x35, 1, 2, 3, 4, 5, 6};
  const std::array<uint8_t, 9> manual{0x34, 0x12, 0x35, 1, 2, 3, 4, 5, 6};
  EXPECT_EQ(e2e_crc(0x1234, d), crc8_sae_j1850(manual));
  EXPECT_NE(e2e_crc(0x1234, d), e2e_crc(0x1235, d));  // low byte counts
  EXPECT_NE(e2e_crc(0x1234, d), e2e_crc(0x1334, d));  // high byte counts
  d[0] = 0xAB;                                          // the CRC byte itself does not
  EXPECT_EQ(e2e_crc(0x1234, d), crc8_sae_j1850(manual));
}

struct Link {
  E2EConfig cfg{0xE100, 3};
  E2ESenderState tx;
  E2EReceiverState rx;
  std::array<uint8_t, 8> frame(uint8_t payload = 0x5A) {
    std::array<uint8_t, 8> d{0, 0, payload, 0, 0, 0, 0, 0};
    e2e_protect(cfg, tx, d);
    return d;
  }
  E2EStatus check(const std::array<uint8_t, 8>& d) { return e2e_check(cfg, rx, d); }
};

TEST(E2E, FirstFrameIsInitialThenConsecutiveFramesAreOk) {
  Link l;
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Initial);
  for (int i = 0; i < 40; ++i) EXPECT_EQ(l.check(l.frame()), E2EStatus::Ok) << i;  // wraps 15 -> 0
}

TEST(E2E, SenderCounterRunsModulo16InBits8To11) {
  Link l;
  for (int i = 0; i < 20; ++i) EXPECT_EQ(l.frame()[1] & 0x0F, i % 16);
}

TEST(E2E, SameCounterTwiceIsRepeatedAndDoesNotMoveTheReference) {
  Link l;
  l.check(l.frame());
  const auto f = l.frame();
  EXPECT_EQ(l.check(f), E2EStatus::Ok);
  EXPECT_EQ(l.check(f), E2EStatus::Repeated);
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Ok);
}

TEST(E2E, GapsUpToMaxDeltaAreOkSomeLostWithTheLostCount) {
  Link l;
  l.check(l.frame());
  l.frame();  // lost
  EXPECT_EQ(l.check(l.frame()), E2EStatus::OkSomeLost);
  EXPECT_EQ(l.rx.lost_frames, 1);
  l.frame();
  l.frame();  // two lost: delta 3 == max_delta_counter
  EXPECT_EQ(l.check(l.frame()), E2EStatus::OkSomeLost);
  EXPECT_EQ(l.rx.lost_frames, 2);
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Ok);
}

TEST(E2E, GapBeyondMaxDeltaIsWrongSequenceThenResynchronises) {
  Link l;
  l.check(l.frame());
  for (int i = 0; i < 3; ++i) l.frame();  // delta 4 > 3
  EXPECT_EQ(l.check(l.frame()), E2EStatus::WrongSequence);
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Ok);
}

TEST(E2E, MaxDeltaCounterIsAParameter) {
  Link l;
  l.cfg.max_delta_counter = 1;
  l.check(l.frame());
  l.frame();
  EXPECT_EQ(l.check(l.frame()), E2EStatus::WrongSequence);
  l.cfg.max_delta_counter = 15;
  for (int i = 0; i < 14; ++i) l.frame();
  EXPECT_EQ(l.check(l.frame()), E2EStatus::OkSomeLost);
  EXPECT_EQ(l.rx.lost_frames, 14);
}

TEST(E2E, AnySingleBitFlipIsWrongCrcAndLeavesTheStateAlone) {
  Link l;
  l.check(l.frame());
  const auto good = l.frame();
  for (int bit = 0; bit < 64; ++bit) {
    auto bad = good;
    bad[static_cast<std::size_t>(bit / 8)] ^= static_cast<uint8_t>(1u << (bit % 8));
    const E2EReceiverState before = l.rx;
    EXPECT_EQ(l.check(bad), E2EStatus::WrongCrc) << bit;
    EXPECT_EQ(l.rx.last_counter, before.last_counter);
  }
  EXPECT_EQ(l.check(good), E2EStatus::Ok);
}

TEST(E2E, WrongDataIdIsWrongCrc) {
  Link l;
  auto f = l.frame();
  E2EConfig other{0xE101, 3};
  EXPECT_EQ(e2e_check(other, l.rx, f), E2EStatus::WrongCrc);
}

TEST(E2E, TimeoutIsReportedAndTheNextFrameIsInitial) {
  Link l;
  l.check(l.frame());
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Ok);
  EXPECT_EQ(l.rx.timeout(), E2EStatus::Timeout);
  for (int i = 0; i < 7; ++i) l.frame();  // whatever the counter did meanwhile
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Initial);
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Ok);
}

TEST(E2E, TooShortDataIsWrongCrcNotACrash) {
  E2EReceiverState rx;
  EXPECT_EQ(e2e_check(E2EConfig{}, rx, std::span<const uint8_t>{}), E2EStatus::WrongCrc);
  const std::array<uint8_t, 1> one{0};
  EXPECT_EQ(e2e_check(E2EConfig{}, rx, one), E2EStatus::WrongCrc);
}

}  // namespace
}  // namespace tether::can
