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

TEST(E2E, GapBeyondMaxDeltaIsWrongSequenceAndTheSecondConsecutiveFrameResynchronises) {
  Link l;
  l.check(l.frame());
  for (int i = 0; i < 3; ++i) l.frame();  // delta 4 > 3
  EXPECT_EQ(l.check(l.frame()), E2EStatus::WrongSequence);
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Initial);  // two consecutive frames: new reference
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Ok);
}

TEST(E2E, OutOfSequenceFrameDoesNotMoveTheReference) {
  Link l;
  l.check(l.frame());
  const uint8_t last = l.rx.last_counter;
  std::array<uint8_t, 8> forged{0, 0, 0xA1, 0, 0, 0, 0, 0};
  E2ESenderState attacker{static_cast<uint8_t>((last + 8) & 0x0F)};
  e2e_protect(l.cfg, attacker, forged);
  EXPECT_EQ(l.check(forged), E2EStatus::WrongSequence);
  EXPECT_EQ(l.rx.last_counter, last);
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Ok);  // the live sender is not disturbed
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Ok);
}

TEST(E2E, ResyncFramesIsAParameterAndOnlyConsecutiveFramesCount) {
  Link l;
  l.rx.resync_frames = 3;
  l.check(l.frame());
  for (int i = 0; i < 5; ++i) l.frame();  // sender jumps by 6 (a restart, say)
  EXPECT_EQ(l.check(l.frame()), E2EStatus::WrongSequence);
  EXPECT_EQ(l.check(l.frame()), E2EStatus::WrongSequence);
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Initial);
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Ok);
  // a gap inside the run starts it again
  for (int i = 0; i < 5; ++i) l.frame();
  EXPECT_EQ(l.check(l.frame()), E2EStatus::WrongSequence);
  l.frame();
  l.frame();
  l.frame();
  l.frame();  // counter now 5 past the run's last frame: out of sequence again, run restarts
  EXPECT_EQ(l.check(l.frame()), E2EStatus::WrongSequence);
  EXPECT_EQ(l.check(l.frame()), E2EStatus::WrongSequence);
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Initial);
}

TEST(E2E, AFrameInSequenceWithTheReferenceEndsTheCandidateRun) {
  Link l;
  l.check(l.frame());
  std::array<uint8_t, 8> a{0, 0, 0xA1, 0, 0, 0, 0, 0}, b = a;
  E2ESenderState attacker{static_cast<uint8_t>((l.rx.last_counter + 8) & 0x0F)};
  e2e_protect(l.cfg, attacker, a);
  e2e_protect(l.cfg, attacker, b);  // a, b consecutive
  EXPECT_EQ(l.check(a), E2EStatus::WrongSequence);
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Ok);
  EXPECT_EQ(l.check(b), E2EStatus::WrongSequence);  // not the second of a run any more
  EXPECT_EQ(l.check(l.frame()), E2EStatus::Ok);
}

TEST(E2E, ARunThatReachesTheOldReferenceCounterStillResynchronises) {
  // tether-fault's primer + command when the primer's counter is one below the receiver's
  // reference: primer out of sequence, command equal to the reference, yet the second of a run.
  Link l;
  l.check(l.frame());
  const uint8_t last = l.rx.last_counter;
  E2ESenderState tool{static_cast<uint8_t>((last - 1) & 0x0F)};
  std::array<uint8_t, 8> primer{0, 0, 0xA1, 0, 0, 0, 0, 0}, command = primer;
  e2e_protect(l.cfg, tool, primer);
  e2e_protect(l.cfg, tool, command);
  EXPECT_EQ(l.check(primer), E2EStatus::WrongSequence);
  EXPECT_EQ(l.check(command), E2EStatus::Initial);
  // a plain repeat, with no run before it, is still Repeated
  Link m;
  m.check(m.frame());
  std::array<uint8_t, 8> again{0, 0, 0x5A, 0, 0, 0, 0, 0};
  E2ESenderState same{m.rx.last_counter};
  e2e_protect(m.cfg, same, again);
  EXPECT_EQ(m.check(again), E2EStatus::Repeated);
}

TEST(E2E, MaxDeltaCounterIsAParameter) {
  Link l;
  l.cfg.max_delta_counter = 1;
  l.check(l.frame());
  l.frame();
  EXPECT_EQ(l.check(l.frame()), E2EStatus::WrongSequence);
  Link w;
  w.cfg.max_delta_counter = 15;
  w.check(w.frame());
  for (int i = 0; i < 14; ++i) w.frame();
  EXPECT_EQ(w.check(w.frame()), E2EStatus::OkSomeLost);
  EXPECT_EQ(w.rx.lost_frames, 14);
}

// Replay acceptance: a captured sequence of 8 consecutive frames (counters c..c+7) replayed to a
// receiver synchronised on a sender at counter r, for every offset c - r (16 cases).
struct ReplayCounts {
  int lone_accepted = 0;               // the sender silent: replayed frames accepted (of 128)
  int interleaved_replay_accepted = 0; // one replayed frame after each live frame (of 128)
  int interleaved_live_accepted = 0;   // live frames accepted meanwhile (of 128)
  int single_live_accepted = 0;        // one replayed frame, then 8 live frames (of 128)
};
ReplayCounts measure_replay(uint8_t resync_frames) {
  const E2EConfig cfg{0xE100, 3};
  auto mk = [&](unsigned counter, uint8_t tag) {
    E2ESenderState tx{static_cast<uint8_t>(counter & 0x0F)};
    std::array<uint8_t, 8> d{0, 0, tag, 0, 0, 0, 0, 0};
    e2e_protect(cfg, tx, d);
    return d;
  };
  auto ok = [](E2EStatus s) { return s == E2EStatus::Ok || s == E2EStatus::OkSomeLost || s == E2EStatus::Initial; };
  ReplayCounts n;
  for (unsigned d = 0; d < 16; ++d) {
    const unsigned r = 5, c = r + d;
    auto synced = [&] {
      E2EReceiverState rx;
      rx.resync_frames = resync_frames;
      e2e_check(cfg, rx, mk(r, 1));
      return rx;
    };
    E2EReceiverState a = synced(), b = synced(), s = synced();
    e2e_check(cfg, s, mk(c, 2));
    for (unsigned i = 0; i < 8; ++i) {
      n.lone_accepted += ok(e2e_check(cfg, a, mk(c + i, 2)));
      n.interleaved_live_accepted += ok(e2e_check(cfg, b, mk(r + 1 + i, 1)));
      n.interleaved_replay_accepted += ok(e2e_check(cfg, b, mk(c + i, 2)));
      n.single_live_accepted += ok(e2e_check(cfg, s, mk(r + 1 + i, 1)));
    }
  }
  return n;
}

// The resync rule before hardening (counter taken at once on WrongSequence) measured 115, 24,
// 37 and 115 of 128 here. What the 4-bit counter still cannot tell: a replay whose counters fall
// within max_delta_counter of the live sender's (24 = offsets 1..3), and a replayed sequence
// while the sender is silent (it looks like a restarted sender, which must be followed).
TEST(E2E, ReplayedSequenceNoLongerDisturbsALiveSender) {
  const ReplayCounts n = measure_replay(kDefaultResyncFrames);
  EXPECT_EQ(n.interleaved_replay_accepted, 24);  // was 24
  EXPECT_EQ(n.interleaved_live_accepted, 107);   // was 37
  EXPECT_EQ(n.single_live_accepted, 125);        // was 115
  EXPECT_EQ(n.lone_accepted, 115);               // was 115
  const ReplayCounts strict = measure_replay(3);
  EXPECT_EQ(strict.lone_accepted, 103);          // one frame fewer per resync
  EXPECT_EQ(strict.interleaved_live_accepted, 107);
}

}  // namespace
}  // namespace tether::can
