// BacklogGate: tether-plant's loop integrates a backlog from the past without ticking (so it
// publishes no sample of the interval it missed), waits a short grace for the rest of it, and
// otherwise ticks on every pass as before.
#include "plant/backlog_gate.hpp"

#include <gtest/gtest.h>

namespace tether::plant {
namespace {

constexpr int64_t kMs = 1'000'000;

TEST(BacklogGate, LagIsThreeSensorPeriodsOfWallTimeAndTheGraceAtMostTwentyMilliseconds) {
  const BacklogGate x1800(10.0, 1800.0);  // 10 s samples at x1800: 5.56 ms of wall per sample
  EXPECT_EQ(x1800.lag_ns(), static_cast<int64_t>(3 * 10.0 / 1800.0 * 1e9));
  EXPECT_EQ(x1800.grace_ns(), x1800.lag_ns());  // 16.7 ms < 20 ms
  const BacklogGate x1(10.0, 1.0);
  EXPECT_EQ(x1.lag_ns(), 30'000 * kMs);
  EXPECT_EQ(x1.grace_ns(), 20 * kMs);
}

TEST(BacklogGate, CurrentFramesAndEmptyPassesTickAsBefore) {
  BacklogGate g(10.0, 1800.0);
  EXPECT_TRUE(g.may_tick(100 * kMs, true, 99 * kMs));   // arrived 1 ms ago
  EXPECT_TRUE(g.may_tick(200 * kMs, false, 0));         // nothing read: the deadline's tick
  EXPECT_TRUE(g.may_tick(300 * kMs, true, 300 * kMs - g.lag_ns()));  // exactly the lag: current
  EXPECT_EQ(g.wait_ns(300 * kMs, 7 * kMs), 7 * kMs);
  EXPECT_EQ(g.backlog_passes(), 0u);
}

TEST(BacklogGate, ABacklogIsReadWithoutTicksThenTheGraceEndsItOrAFrameOfThePresentDoes) {
  BacklogGate g(10.0, 1800.0);
  const int64_t resume = 10'000 * kMs;
  // Frames queued 5 s ago: a backlog pass, no tick, the wait shortened to the grace.
  EXPECT_FALSE(g.may_tick(resume, true, resume - 5000 * kMs));
  EXPECT_EQ(g.wait_ns(resume, 50 * kMs), g.grace_ns());
  EXPECT_EQ(g.wait_ns(resume + 5 * kMs, 50 * kMs), g.grace_ns() - 5 * kMs);
  // The queue ran dry: still no tick while the grace runs (the sender re-sends the rest).
  EXPECT_FALSE(g.may_tick(resume + 2 * kMs, false, 0));
  // The rest of the backlog (retained frames, 4 s old): no tick, the grace starts again.
  EXPECT_FALSE(g.may_tick(resume + 3 * kMs, true, resume - 4000 * kMs));
  EXPECT_FALSE(g.may_tick(resume + 3 * kMs + g.grace_ns() - 1, false, 0));
  // The grace ran out: tick (integrates to now, publishes the current sample).
  EXPECT_TRUE(g.may_tick(resume + 3 * kMs + g.grace_ns(), false, 0));
  EXPECT_EQ(g.wait_ns(resume + 30 * kMs, 50 * kMs), 50 * kMs);
  EXPECT_EQ(g.backlog_passes(), 2u);
  // Another backlog, ended early by a frame that arrived just now.
  EXPECT_FALSE(g.may_tick(resume + 100 * kMs, true, resume));
  EXPECT_TRUE(g.may_tick(resume + 101 * kMs, true, resume + 101 * kMs));
  EXPECT_TRUE(g.may_tick(resume + 102 * kMs, false, 0));
  EXPECT_EQ(g.backlog_passes(), 3u);
}

TEST(BacklogGate, LockstepNeverGates) {
  BacklogGate g(1.0, 0.0);
  EXPECT_TRUE(g.may_tick(1'000'000 * kMs, true, 0));  // however old the frame
  EXPECT_EQ(g.backlog_passes(), 0u);
  EXPECT_EQ(g.wait_ns(0, 3 * kMs), 3 * kMs);
}

}  // namespace
}  // namespace tether::plant
