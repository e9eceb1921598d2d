#include "can/gw/impair.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>

namespace tether::can::gw {
namespace {

constexpr int64_t kMs = 1'000'000;

::can_frame frame(uint32_t id, uint8_t tag, uint8_t len = 8) {
  ::can_frame f{};
  f.can_id = id;
  f.len = len;
  for (uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<uint8_t>(tag + i);
  return f;
}

Rule rule(const char* text) {
  Rule r;
  std::string err;
  EXPECT_TRUE(parse_rule(text, r, err)) << text << ": " << err;
  return r;
}

std::vector<OutFrame> drain(Impairer& imp, int64_t now_ns) {
  std::vector<OutFrame> out;
  imp.pop_due(now_ns, out);
  return out;
}

TEST(Impairer, PassesEveryFrameUnchangedAndInOrderWithoutRules) {
  Impairer imp(1);
  for (uint8_t i = 0; i < 20; ++i) imp.submit(frame(0x100u + (i % 3), i), i % 2 ? Dir::BtoA : Dir::AtoB, 0);
  auto out = drain(imp, 0);
  ASSERT_EQ(out.size(), 20u);
  for (uint8_t i = 0; i < 20; ++i) {
    EXPECT_EQ(out[i].frame.can_id, 0x100u + (i % 3));
    EXPECT_EQ(out[i].frame.data[0], i);
    EXPECT_EQ(out[i].dir, i % 2 ? Dir::BtoA : Dir::AtoB);
  }
  EXPECT_EQ(imp.counters().rx[0] + imp.counters().rx[1], 20u);
  EXPECT_EQ(imp.counters().fwd[0] + imp.counters().fwd[1], 20u);
  EXPECT_EQ(imp.queued(), 0u);
}

TEST(Impairer, DropWithProbabilityOneRemovesOnlyTheMatchingId) {
  Impairer imp(1);
  imp.add_rule(rule("drop id=0x101"));
  for (uint8_t i = 0; i < 10; ++i) {
    imp.submit(frame(0x101, i), Dir::AtoB, 0);
    imp.submit(frame(0x102, i), Dir::AtoB, 0);
  }
  auto out = drain(imp, 0);
  ASSERT_EQ(out.size(), 10u);
  for (auto& o : out) EXPECT_EQ(o.frame.can_id, 0x102u);
  EXPECT_EQ(imp.counters().dropped_rule, 10u);
}

TEST(Impairer, SeededDropFractionIsNearTheProbabilityAndRepeatable) {
  auto run = [](uint64_t seed) {
    Impairer imp(seed);
    imp.add_rule(rule("drop id=0x101 p=0.25"));
    std::vector<int> kept;
    for (int i = 0; i < 10000; ++i) {
      imp.submit(frame(0x101, static_cast<uint8_t>(i)), Dir::AtoB, i);
      if (!drain(imp, i).empty()) kept.push_back(i);
    }
    return kept;
  };
  auto a = run(42), b = run(42), c = run(43);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  const double dropped = 1.0 - static_cast<double>(a.size()) / 10000.0;
  // Binomial sigma = sqrt(0.25*0.75/10000) = 0.0043: 5 sigma bound.
  EXPECT_NEAR(dropped, 0.25, 0.022);
}

TEST(Impairer, LimitStopsARuleAfterNApplications) {
  Impairer imp(1);
  imp.add_rule(rule("drop id=0x101 n=3"));
  for (uint8_t i = 0; i < 10; ++i) imp.submit(frame(0x101, i), Dir::AtoB, 0);
  auto out = drain(imp, 0);
  ASSERT_EQ(out.size(), 7u);
  EXPECT_EQ(out[0].frame.data[0], 3);
  EXPECT_EQ(imp.rules()[0].applied, 3u);
  EXPECT_EQ(imp.rules()[0].matched, 3u);
}

TEST(Impairer, DirectionSelectorLeavesTheOtherDirectionAlone) {
  Impairer imp(1);
  imp.add_rule(rule("drop id=* dir=ba"));
  imp.submit(frame(0x101, 1), Dir::AtoB, 0);
  imp.submit(frame(0x101, 2), Dir::BtoA, 0);
  auto out = drain(imp, 0);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].dir, Dir::AtoB);
}

TEST(Impairer, FixedDelayReleasesExactlyAtTheDueTime) {
  Impairer imp(1);
  imp.add_rule(rule("delay id=0x101 ms=10"));
  imp.submit(frame(0x101, 1), Dir::AtoB, 5 * kMs);
  imp.submit(frame(0x200, 2), Dir::AtoB, 5 * kMs);  // not delayed: overtakes
  auto first = drain(imp, 5 * kMs);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].frame.can_id, 0x200u);
  ASSERT_TRUE(imp.next_due_ns().has_value());
  EXPECT_EQ(*imp.next_due_ns(), 15 * kMs);
  EXPECT_TRUE(drain(imp, 15 * kMs - 1).empty());
  auto second = drain(imp, 15 * kMs);
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second[0].frame.can_id, 0x101u);
  EXPECT_EQ(imp.counters().delayed, 1u);
  EXPECT_FALSE(imp.next_due_ns().has_value());
}

TEST(Impairer, JitteredDelayStaysWithinBoundsAndSpreads) {
  Impairer imp(7);
  imp.add_rule(rule("delay id=0x101 ms=20 jitter_ms=5"));
  int64_t lo = INT64_MAX, hi = INT64_MIN;
  for (int i = 0; i < 2000; ++i) {
    imp.submit(frame(0x101, 0), Dir::AtoB, 0);
    auto due = imp.next_due_ns();
    ASSERT_TRUE(due.has_value());
    lo = std::min(lo, *due);
    hi = std::max(hi, *due);
    ASSERT_EQ(drain(imp, *due).size(), 1u);
  }
  EXPECT_GE(lo, 15 * kMs);
  EXPECT_LE(hi, 25 * kMs);
  EXPECT_LT(lo, 16 * kMs);  // 2000 draws over an 10 ms span reach both ends
  EXPECT_GT(hi, 24 * kMs);
}

TEST(Impairer, BoundedQueueCountsOverflowInsteadOfGrowing) {
  Impairer imp(1, 4);
  imp.add_rule(rule("delay id=* ms=100"));
  for (uint8_t i = 0; i < 10; ++i) imp.submit(frame(0x101, i), Dir::AtoB, 0);
  EXPECT_EQ(imp.queued(), 4u);
  EXPECT_EQ(imp.counters().queue_overflow, 6u);
  EXPECT_EQ(drain(imp, 100 * kMs).size(), 4u);
}

TEST(Impairer, DuplicateEmitsExtraCopiesSpacedByTheGap) {
  Impairer imp(1);
  imp.add_rule(rule("dup id=0x101 copies=2 gap_ms=1"));
  imp.submit(frame(0x101, 9), Dir::BtoA, 0);
  EXPECT_EQ(drain(imp, 0).size(), 1u);
  EXPECT_EQ(drain(imp, kMs).size(), 1u);
  auto last = drain(imp, 2 * kMs);
  ASSERT_EQ(last.size(), 1u);
  EXPECT_EQ(std::memcmp(last[0].frame.data, frame(0x101, 9).data, 8), 0);
  EXPECT_EQ(imp.counters().duplicated, 2u);
}

TEST(Impairer, ReorderSwapsAFrameWithTheNextOneOfTheSameDirection) {
  Impairer imp(1);
  imp.add_rule(rule("reorder id=0x101 n=1"));
  imp.submit(frame(0x101, 1), Dir::AtoB, 0);
  EXPECT_TRUE(drain(imp, 0).empty());
  imp.submit(frame(0x102, 2), Dir::BtoA, 0);  // other direction does not release it
  imp.submit(frame(0x102, 3), Dir::AtoB, 0);
  auto out = drain(imp, 0);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].frame.data[0], 2);
  EXPECT_EQ(out[1].frame.data[0], 3);
  EXPECT_EQ(out[2].frame.data[0], 1);
  EXPECT_EQ(imp.counters().reordered, 1u);
}

TEST(Impairer, ReorderHoldTimesOutWhenNoFrameFollows) {
  Impairer imp(1);
  imp.add_rule(rule("reorder id=0x101 hold_ms=30"));
  imp.submit(frame(0x101, 1), Dir::AtoB, 0);
  EXPECT_EQ(imp.queued(), 1u);
  ASSERT_TRUE(imp.next_due_ns().has_value());
  EXPECT_EQ(*imp.next_due_ns(), 30 * kMs);
  EXPECT_TRUE(drain(imp, 29 * kMs).empty());
  EXPECT_EQ(drain(imp, 30 * kMs).size(), 1u);
}

TEST(Impairer, FlipWithMaskChangesExactlyThoseBits) {
  Impairer imp(1);
  imp.add_rule(rule("flip id=0x101 byte=2 mask=0x81"));
  const auto in = frame(0x101, 0x10);
  imp.submit(in, Dir::AtoB, 0);
  imp.submit(frame(0x102, 0x10), Dir::AtoB, 0);
  auto out = drain(imp, 0);
  ASSERT_EQ(out.size(), 2u);
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(out[0].frame.data[i], i == 2 ? (in.data[i] ^ 0x81) : in.data[i]) << i;
    EXPECT_EQ(out[1].frame.data[i], in.data[i]);
  }
  EXPECT_EQ(imp.counters().flipped, 1u);
}

TEST(Impairer, RandomSingleBitFlipStaysInsideTheFramesLength) {
  Impairer imp(3);
  imp.add_rule(rule("flip id=0x101 bits=1"));
  for (int k = 0; k < 500; ++k) {
    const auto in = frame(0x101, static_cast<uint8_t>(k), 3);
    imp.submit(in, Dir::AtoB, 0);
    auto out = drain(imp, 0);
    ASSERT_EQ(out.size(), 1u);
    int distance = 0;
    for (int i = 0; i < 8; ++i) distance += std::popcount(static_cast<unsigned>(out[0].frame.data[i] ^ in.data[i]));
    EXPECT_EQ(distance, 1);
    for (int i = 3; i < 8; ++i) EXPECT_EQ(out[0].frame.data[i], 0);
  }
}

TEST(Impairer, CutDropsTrafficAndInFlightFramesUntilRestored) {
  Impairer imp(1);
  imp.add_rule(rule("delay id=* ms=10"));
  imp.submit(frame(0x101, 1), Dir::AtoB, 0);
  imp.submit(frame(0x101, 2), Dir::BtoA, 0);
  imp.set_cut(DirSel::AtoB, true, 1);
  imp.submit(frame(0x101, 3), Dir::AtoB, 2);
  imp.submit(frame(0x101, 4), Dir::BtoA, 2);
  auto out = drain(imp, 20 * kMs);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].dir, Dir::BtoA);
  EXPECT_EQ(out[1].dir, Dir::BtoA);
  EXPECT_EQ(imp.counters().dropped_cut, 2u);  // one in flight, one submitted while cut
  imp.set_cut(DirSel::Both, false, 3);
  imp.submit(frame(0x101, 5), Dir::AtoB, 30 * kMs);
  EXPECT_EQ(drain(imp, 40 * kMs).size(), 1u);
}

TEST(ParseRule, RoundTripsThroughFormat) {
  for (const char* text : {"drop id=0x101 p=0.25 dir=ab", "delay id=0x120/0x7F0 ms=12.5 jitter_ms=3",
                           "dup id=* copies=3 gap_ms=2 n=5", "reorder id=0x7 p=0.5 hold_ms=40",
                           "flip id=0x101 byte=7 mask=0x10", "flip id=0x101 bits=3 dir=ba"}) {
    Rule a = rule(text);
    Rule b = rule(format_rule(a).c_str());
    EXPECT_EQ(format_rule(a), format_rule(b)) << text;
  }
}

TEST(ParseRule, RejectsBadInputWithOneLineMessages) {
  for (const char* text :
       {"", "   ", "smash id=1", "drop", "drop id=", "drop id=0x20000000", "drop id=xyz",
        "drop id=1 p=1.5", "drop id=1 p=-0.1", "drop id=1 p=nan", "drop id=1 p=inf", "drop id=1 dir=up",
        "drop id=1 ms=3", "delay id=1 ms=-1", "delay id=1 ms=1e300", "delay id=1 jitter_ms=abc",
        "dup id=1 copies=0", "dup id=1 copies=65", "flip id=1 byte=8", "flip id=1 mask=0",
        "flip id=1 mask=0x100", "flip id=1 bits=0", "drop id=1 n=-1", "drop id=1 junk",
        "drop id=1 =3", "reorder id=1 hold_ms=", "drop id=1/0x40000000"}) {
    Rule r;
    std::string err;
    EXPECT_FALSE(parse_rule(text, r, err)) << "accepted: '" << text << "'";
    EXPECT_FALSE(err.empty()) << text;
    EXPECT_EQ(err.find('\n'), std::string::npos) << text;
  }
}

TEST(ControlCommand, DrivesRulesCutAndStats) {
  Impairer imp(1);
  EXPECT_EQ(handle_command(imp, "add drop id=0x101", 0), "ok handle=1");
  EXPECT_EQ(handle_command(imp, "add delay id=0x102 ms=5", 0), "ok handle=2");
  EXPECT_EQ(imp.rules().size(), 2u);
  EXPECT_EQ(handle_command(imp, "del 1", 0), "ok");
  EXPECT_EQ(handle_command(imp, "del 1", 0).rfind("err", 0), 0u);
  auto rules = handle_command(imp, "rules", 0);
  EXPECT_NE(rules.find("#2 delay id=0x102"), std::string::npos) << rules;
  EXPECT_EQ(handle_command(imp, "cut ab", 0), "ok");
  EXPECT_TRUE(imp.is_cut(Dir::AtoB));
  EXPECT_FALSE(imp.is_cut(Dir::BtoA));
  imp.submit(frame(0x200, 0), Dir::AtoB, 0);
  auto stats = handle_command(imp, "stats", 0);
  EXPECT_NE(stats.find("dropped_cut=1"), std::string::npos) << stats;
  EXPECT_NE(stats.find("cut_ab=1 cut_ba=0"), std::string::npos) << stats;
  EXPECT_EQ(handle_command(imp, "restore", 0), "ok");
  EXPECT_FALSE(imp.is_cut(Dir::AtoB));
  EXPECT_EQ(handle_command(imp, "clear", 0), "ok");
  EXPECT_TRUE(imp.rules().empty());
  for (const char* bad : {"", "frobnicate", "add", "add smash id=1", "del", "del x", "cut sideways",
                          "cut ab ba", "stats now", "clear all"}) {
    auto reply = handle_command(imp, bad, 0);
    EXPECT_EQ(reply.rfind("err ", 0), 0u) << bad << " -> " << reply;
    EXPECT_EQ(reply.find('\n'), std::string::npos);
  }
}

}  // namespace
}  // namespace tether::can::gw

namespace tether::can::gw {
namespace {

TEST(SimTimeWindow, RuleIsActiveOnlyInsideItsWindow) {
  Impairer imp(1);
  Rule r;
  std::string err;
  ASSERT_TRUE(parse_rule("drop id=0x110 from_s=100 to_s=200", r, err)) << err;
  imp.add_rule(r);
  std::vector<OutFrame> out;
  auto pass = [&](double t) {
    imp.observe_sim_time(t, 0);
    ::can_frame f{};
    f.can_id = 0x110;
    f.len = 8;
    imp.submit(f, Dir::BtoA, 0);
    out.clear();
    return imp.pop_due(0, out) == 1;
  };
  EXPECT_TRUE(pass(99));
  EXPECT_FALSE(pass(100));
  EXPECT_FALSE(pass(199));
  EXPECT_TRUE(pass(200));
  EXPECT_TRUE(pass(150));  // time is monotonic: a replayed old sample does not reopen the window
  EXPECT_EQ(imp.sim_time_s(), 200);
}

TEST(SimTimeWindow, ScheduledFrameIsQueuedWhenItsTimeIsReached) {
  Impairer imp(1);
  EXPECT_EQ(handle_command(imp, "at 50 ab 210#01020304", 0), "ok");
  EXPECT_EQ(handle_command(imp, "at 50 both 210#01", 0).rfind("err", 0), 0u);
  EXPECT_EQ(handle_command(imp, "at x ab 210#01", 0).rfind("err", 0), 0u);
  EXPECT_EQ(handle_command(imp, "at 5 ab 210#0", 0).rfind("err", 0), 0u);
  EXPECT_EQ(handle_command(imp, "at 5 ab 210#zz", 0).rfind("err", 0), 0u);
  EXPECT_EQ(handle_command(imp, "at 5 ab 210#000102030405060708", 0).rfind("err", 0), 0u);
  std::vector<OutFrame> out;
  imp.observe_sim_time(49, 7);
  EXPECT_EQ(imp.pop_due(7, out), 0u);
  imp.observe_sim_time(50, 8);
  ASSERT_EQ(imp.pop_due(8, out), 1u);
  EXPECT_EQ(out[0].dir, Dir::AtoB);
  EXPECT_EQ(out[0].frame.can_id, 0x210u);
  EXPECT_EQ(out[0].frame.len, 4);
  EXPECT_EQ(out[0].frame.data[3], 4);
  EXPECT_EQ(imp.scheduled_pending(), 0u);
  EXPECT_EQ(imp.counters().scheduled_sent, 1u);
}

TEST(Impairer, LeadingZeroNumbersAreDecimalNeverOctal) {
  Impairer imp(1);
  for (int i = 1; i <= 10; ++i) ASSERT_EQ(handle_command(imp, "add drop id=0x101", 0), "ok handle=" + std::to_string(i));
  EXPECT_EQ(handle_command(imp, "del 010", 0), "ok");  // rule 10, not rule 8
  ASSERT_EQ(imp.rules().size(), 9u);
  for (const auto& e : imp.rules()) EXPECT_NE(e.handle, 10);
  EXPECT_EQ(handle_command(imp, "del 08", 0), "ok");  // decimal: valid, rule 8
  EXPECT_EQ(handle_command(imp, "del 0x1", 0), "ok");
  EXPECT_EQ(imp.rules().size(), 7u);
  Rule r;
  std::string err;
  ASSERT_TRUE(parse_rule("drop id=0101", r, err)) << err;
  EXPECT_EQ(r.match.id, 101u);  // not 0x41
  EXPECT_FALSE(parse_rule("drop id=0x0x10", r, err));
  EXPECT_FALSE(parse_rule("drop id=0x-1", r, err));
  EXPECT_FALSE(parse_rule("drop id= 12", r, err));
}

TEST(Impairer, RuleTableIsBoundedAndRefusesBeyond256) {
  Impairer imp(1);
  for (int i = 1; i <= 256; ++i) ASSERT_EQ(handle_command(imp, "add drop id=0x101", 0), "ok handle=" + std::to_string(i));
  EXPECT_EQ(handle_command(imp, "add drop id=0x101", 0).rfind("err", 0), 0u);
  EXPECT_EQ(imp.rules().size(), 256u);
  EXPECT_EQ(handle_command(imp, "del 1", 0), "ok");
  EXPECT_EQ(handle_command(imp, "add drop id=0x101", 0), "ok handle=257");
}

}  // namespace
}  // namespace tether::can::gw
