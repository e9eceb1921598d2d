// BusPump over the mem: bus: bursts, burst limit, logging of both directions, failed sends.
#include "can/bus/pump.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace tether::can {
namespace {

std::unique_ptr<Bus> open_pump_bus(const char* spec) {
  auto r = open_bus(spec);
  EXPECT_TRUE(r.bus) << r.error;
  return std::move(r.bus);
}

::can_frame frame(canid_t id, uint8_t b0) {
  ::can_frame f{};
  f.can_id = id;
  f.can_dlc = 1;
  f.data[0] = b0;
  return f;
}

struct RecordingLog : FrameLog {
  std::vector<std::pair<int64_t, canid_t>> lines;
  void log(int64_t t, const ::can_frame& f) override { lines.emplace_back(t, f.can_id); }
};

TEST(BusPump, ReceiveHandsOverEveryPendingFrameInOrderThenTimesOut) {
  auto a = open_pump_bus("mem:pump1"), b = open_pump_bus("mem:pump1");
  for (uint8_t i = 0; i < 5; ++i) ASSERT_EQ(a->send(frame(0x100 + i, i)), BusStatus::Ok);
  RecordingLog log;
  BusPump pump(*b, &log);
  std::vector<canid_t> seen;
  EXPECT_EQ(pump.receive(0, [&](const RxFrame& rx) { seen.push_back(rx.frame.can_id); }), BusStatus::Timeout);
  EXPECT_EQ(seen, (std::vector<canid_t>{0x100, 0x101, 0x102, 0x103, 0x104}));
  EXPECT_EQ(pump.counters().rx_frames, 5u);
  ASSERT_EQ(log.lines.size(), 5u);
  EXPECT_EQ(log.lines[0].second, 0x100u);
  EXPECT_GT(log.lines[0].first, 0);  // the receive timestamp
}

TEST(BusPump, BurstLimitStopsWithOkAndLeavesTheRestQueued) {
  auto a = open_pump_bus("mem:pump2"), b = open_pump_bus("mem:pump2");
  for (uint8_t i = 0; i < 4; ++i) ASSERT_EQ(a->send(frame(0x200, i)), BusStatus::Ok);
  BusPump pump(*b);
  int n = 0;
  EXPECT_EQ(pump.receive(0, [&](const RxFrame&) { ++n; }, 3), BusStatus::Ok);
  EXPECT_EQ(n, 3);
  EXPECT_EQ(pump.receive(0, [&](const RxFrame&) { ++n; }, 3), BusStatus::Timeout);
  EXPECT_EQ(n, 4);
}

TEST(BusPump, SendSendsAllInOrderLogsThemAndCountsFailures) {
  auto a = open_pump_bus("mem:pump3"), b = open_pump_bus("mem:pump3");
  RecordingLog log;
  BusPump pump(*a, &log);
  ::can_frame bad = frame(0x300, 0);
  bad.can_dlc = 9;  // rejected by every backend
  const std::vector<::can_frame> out{frame(0x301, 1), bad, frame(0x302, 2)};
  EXPECT_EQ(pump.send(out, 1234), 1u);
  EXPECT_EQ(pump.counters().tx_frames, 2u);
  EXPECT_EQ(pump.counters().tx_failed, 1u);
  EXPECT_EQ(pump.last_tx_status(), BusStatus::Error);
  ASSERT_EQ(log.lines.size(), 3u);
  EXPECT_EQ(log.lines[2], (std::pair<int64_t, canid_t>{1234, 0x302}));
  std::vector<canid_t> got;
  BusPump rx(*b);
  rx.receive(0, [&](const RxFrame& f) { got.push_back(f.frame.can_id); });
  EXPECT_EQ(got, (std::vector<canid_t>{0x301, 0x302}));
}

TEST(BusPump, WaitsForTheFirstFrameAtMostTheTimeout) {
  auto b = open_pump_bus("mem:pump4");
  BusPump pump(*b);
  int n = 0;
  EXPECT_EQ(pump.receive(5'000'000, [&](const RxFrame&) { ++n; }), BusStatus::Timeout);
  EXPECT_EQ(n, 0);
}

TEST(BusPump, BurstsLongerThanOneBatchArriveWholeInOrderAndTheLimitCutsAcrossBatches) {
  auto a = open_pump_bus("mem:pump5"), b = open_pump_bus("mem:pump5");
  constexpr uint32_t kFrames = 3 * BusPump::kBatch + 5;
  std::vector<::can_frame> out;
  for (uint32_t i = 0; i < kFrames; ++i) out.push_back(frame(0x400, static_cast<uint8_t>(i)));
  BusPump tx(*a);
  EXPECT_EQ(tx.send(out, 1), 0u);
  EXPECT_EQ(tx.counters().tx_frames, kFrames);
  BusPump rx(*b);
  std::vector<uint8_t> seen;
  const std::size_t limit = BusPump::kBatch + 3;
  EXPECT_EQ(rx.receive(0, [&](const RxFrame& f) { seen.push_back(f.frame.data[0]); }, limit), BusStatus::Ok);
  EXPECT_EQ(seen.size(), limit);
  EXPECT_EQ(rx.receive(0, [&](const RxFrame& f) { seen.push_back(f.frame.data[0]); }), BusStatus::Timeout);
  ASSERT_EQ(seen.size(), kFrames);
  for (uint32_t i = 0; i < kFrames; ++i) EXPECT_EQ(seen[i], static_cast<uint8_t>(i));
  EXPECT_EQ(rx.counters().rx_frames, kFrames);
}

}  // namespace
}  // namespace tether::can
